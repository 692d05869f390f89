"""The one Zenoh config builder and its error translation: endpoints, config files, --cfg inserts,
process options, and short messages instead of Rust source paths."""

from __future__ import annotations

import json

import pytest
from unopush.errors import ConfigError, TransportError
from unopush.transport import session
from unopush.transport.session import ZenohConfig, explain, free_tcp_port, open_session

# what zenoh 1.x raises, verbatim
RAW_UNREACHABLE = ("Unable to connect to any of [Single(tcp/127.0.0.1:1)]!  at /root/.cargo/git/checkouts/"
                   "zenoh-9c599d5ef3e0480e/cc83980/zenoh/src/net/runtime/orchestrator.rs:447.")
RAW_VARIANT = ('Json5Err(Message { msg: "unknown variant `bogus`, expected one of `router`, `peer`, `client`", '
               "location: Some(Location { line: 1, column: 1 }) }) at /root/.cargo/git/checkouts/"
               "zenoh-9c599d5ef3e0480e/cc83980/zenoh/src/api/config.rs:86.")
RAW_KEY = 'Str("unknown key") at /root/.cargo/git/checkouts/zenoh-9c599d5ef3e0480e/cc83980/zenoh/src/api/config.rs:86.'


@pytest.mark.parametrize("raw, short", [
    (RAW_UNREACHABLE, "nothing answers there (is the router running?)"),
    (RAW_VARIANT, "unknown variant 'bogus', expected one of 'router', 'peer', 'client'"),
    (RAW_KEY, "unknown key"),
])
def test_zenoh_errors_lose_their_rust_paths(raw, short):
    assert explain(Exception(raw)) == short


def test_endpoints_are_a_tuple_from_a_string_a_list_or_a_comma_list():
    assert ZenohConfig(connect="tcp/a:1").connect == ("tcp/a:1",)
    assert ZenohConfig(connect=["tcp/a:1", "tcp/b:2,tcp/c:3"]).connect == ("tcp/a:1", "tcp/b:2", "tcp/c:3")
    assert ZenohConfig(connect="").connect is None and ZenohConfig().endpoints == ("tcp/127.0.0.1:7447",)


def test_without_a_file_the_built_in_defaults_apply():
    conf = ZenohConfig(connect=("tcp/a:1", "tcp/b:2")).to_zenoh()
    assert json.loads(conf.get_json("connect/endpoints")) == ["tcp/a:1", "tcp/b:2"]
    assert json.loads(conf.get_json("mode")) == "client"
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False


def test_a_config_file_replaces_the_defaults_and_explicit_options_go_on_top(tmp_path):
    path = tmp_path / "cell.json5"
    path.write_text('{ mode: "peer", connect: { endpoints: ["tcp/10.0.0.9:7447"] } }')
    conf = ZenohConfig(config_file=str(path)).to_zenoh()
    assert json.loads(conf.get_json("connect/endpoints")) == ["tcp/10.0.0.9:7447"]
    assert json.loads(conf.get_json("mode")) == "peer"
    conf = ZenohConfig(config_file=str(path), connect="tcp/a:1", mode="client",
                       cfg=("transport/link/tx/lease:2345",)).to_zenoh()
    assert json.loads(conf.get_json("connect/endpoints")) == ["tcp/a:1"]
    assert json.loads(conf.get_json("mode")) == "client"
    assert json.loads(conf.get_json("transport/link/tx/lease")) == 2345


@pytest.mark.parametrize("config, needle", [
    (ZenohConfig(cfg=("no/such/key:1",)), "--cfg no/such/key:1: unknown key"),
    (ZenohConfig(mode="bogus"), "mode: unknown variant 'bogus'"),
    (ZenohConfig(config_file="/no/such/zenoh.json5"), "Zenoh config file /no/such/zenoh.json5: No such file"),
])
def test_refused_settings_are_config_errors_without_rust_paths(config, needle):
    with pytest.raises(ConfigError) as exc:
        config.to_zenoh()
    assert str(exc.value).startswith(needle) and ".rs:" not in str(exc.value)


def test_over_takes_what_is_set_and_keeps_the_rest():
    env = ZenohConfig(connect="tcp/env:1", config_file="env.json5", cfg=("a:1",))
    cli = ZenohConfig(mode="peer", cfg=("b:2",))
    merged = cli.over(env)
    assert (merged.connect, merged.mode, merged.config_file, merged.cfg) == (("tcp/env:1",), "peer", "env.json5",
                                                                             ("a:1", "b:2"))


def test_no_router_is_a_short_transport_error():
    with pytest.raises(TransportError) as exc:
        open_session(ZenohConfig(connect=f"tcp/127.0.0.1:{free_tcp_port()}"))
    assert "is the router running" in str(exc.value) and ".rs:" not in str(exc.value)


def test_process_options_fill_what_an_endpoint_leaves_unset(router_endpoint, monkeypatch):
    """The sim endpoint and the Franka bridge open ZenohConfig(connect=...): the command line's other
    options reach their session through set_process_options."""
    monkeypatch.setattr(session, "_process_options", None)
    open_session(ZenohConfig(connect=router_endpoint)).close()
    session.set_process_options(ZenohConfig(cfg=('mode:"bogus"',)))
    with pytest.raises(ConfigError):
        open_session(ZenohConfig(connect=router_endpoint))


def test_credentials_come_from_the_config_else_from_the_environment():
    env = {"UNOPUSH_ZENOH_USER": "sim", "UNOPUSH_ZENOH_PASSWORD": "pw"}
    with_env = session.with_environment_credentials
    assert with_env(ZenohConfig(), {}) == ZenohConfig()  # nothing set: the config file's, if any
    assert (with_env(ZenohConfig(), env).user, with_env(ZenohConfig(), env).password) == ("sim", "pw")
    named = with_env(ZenohConfig(user="sim"), env)  # the file names the user, the unit's environment the secret
    assert (named.user, named.password) == ("sim", "pw")
    other = with_env(ZenohConfig(user="service"), env)  # another user's password is never taken
    assert (other.user, other.password) == ("service", None)
    explicit = with_env(ZenohConfig(user="service", password="s"), env)
    assert (explicit.user, explicit.password) == ("service", "s")
