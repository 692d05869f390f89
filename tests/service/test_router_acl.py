"""The deployment router config (deploy/router.json5) loads, authenticates and enforces least privilege,
each claim checked with real sessions against one real router: every key has its one writer, operators
send goals and read but write, serve and declare nothing, and only sim-admin resets the sim.

Each denial has a positive control on the same router (the legitimate producer's put arrives, the
owner's token is seen, sim-admin's reset is answered), so a denial never passes because nothing works."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import pytest
import zenoh
from unopush.errors import TransportError
from unopush.transport.session import ZenohConfig, free_tcp_port, open_router, open_session

from tests.support.deploy import secured_router_config

USERS = {"service": "s3", "endpoint": "e3", "sim": "m3", "franka": "f3", "camera": "c3", "perception": "p3",
         "operator": "o3", "sim-admin": "a3"}
PREFIX = "uno/acl"
SETTLE_S = 0.3     # for a declaration to reach the router and the other sessions
ARRIVE_S = 5.0     # the longest wait for something that must arrive (a loaded machine)


@pytest.fixture(scope="module")
def secured_router(tmp_path_factory) -> Iterator[str]:
    config = secured_router_config(tmp_path_factory.mktemp("acl"), USERS)
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    router = open_router(endpoint, str(config))
    yield endpoint
    router.close()


Login = Callable[[str], zenoh.Session]


@pytest.fixture
def login(secured_router) -> Iterator[Login]:
    """A new session per call, logged in as the given user; all closed after the test."""
    opened: list[zenoh.Session] = []

    def open_as(user: str) -> zenoh.Session:
        opened.append(client(secured_router, user))
        return opened[-1]

    yield open_as
    for session in opened:
        session.close()


def client(endpoint: str, user: str, password: str | None = None) -> zenoh.Session:
    return open_session(ZenohConfig(connect=endpoint, user=user, password=password or USERS[user]))


def key(suffix: str) -> str:
    return f"{PREFIX}/{suffix}"


def wait_until(condition: Callable[[], bool], timeout_s: float = ARRIVE_S) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.02)
    return condition()


def ok_payloads(session: zenoh.Session, key_expr: str, timeout_s: float = 1.0) -> list[bytes]:
    return [r.ok.payload.to_bytes() for r in session.get(key_expr, payload=b"{}", timeout=timeout_s) if r.ok]


def test_wrong_password_is_refused(secured_router):
    with pytest.raises(TransportError):
        client(secured_router, "operator", "wrong")


# (forger, key, its one producer, a reader of it): the forged put never reaches the reader, the producer's does
FORGED_PUTS = [
    ("operator", "object/pose", "perception", "service"),
    ("operator", "status/endpoint", "sim", "service"),
    ("operator", "status/service", "service", "operator"),
    ("operator", "goal/status", "service", "operator"),
    ("operator", "goal/g1/feedback", "service", "operator"),
    ("operator", "goal/g1/result", "service", "operator"),
    ("operator", "ee/state", "franka", "service"),
    ("operator", "clock", "sim", "service"),
    ("operator", "clock/ack", "service", "sim"),
    ("operator", "camera/top/image", "camera", "perception"),
    ("sim", "object/pose", "perception", "service"),          # the sim's --truth-as-pose is refused too
    ("camera", "status/endpoint", "franka", "service"),
    ("perception", "status/camera", "camera", "operator"),
    ("endpoint", "status/service", "service", "operator"),
    ("franka", "camera/top/image", "sim", "perception"),      # the Franka bridge has no scene of its own
]


@pytest.mark.parametrize(("forger", "suffix", "producer", "reader"), FORGED_PUTS,
                         ids=[f"{f}-{k}" for f, k, _, _ in FORGED_PUTS])
def test_a_forged_put_never_reaches_a_reader_that_gets_the_producers_put(login, forger, suffix, producer, reader):
    received: list[bytes] = []
    login(reader).declare_subscriber(key(suffix), lambda s: received.append(s.payload.to_bytes()))
    forging, producing = login(forger), login(producer)
    publisher = producing.declare_publisher(key(suffix))  # declared, as the real producers publish
    time.sleep(SETTLE_S)
    forging.put(key(suffix), b"forged")
    publisher.put(b"real")
    assert wait_until(lambda: b"real" in received), f"{producer}'s own put on {suffix} did not arrive"
    time.sleep(0.1)
    assert received == [b"real"]


# (forger, token key, its owner): a liveliness watcher sees the owner's token come and go, never the forger's
FORGED_TOKENS = [
    ("operator", "alive/service", "service"),
    ("operator", "lease/holder/service", "service"),
    ("operator", "alive/endpoint", "sim"),
    ("perception", "lease/holder/service", "service"),
    ("camera", "alive/endpoint", "franka"),
    ("franka", "alive/camera", "camera"),
]


@pytest.mark.parametrize(("forger", "suffix", "owner"), FORGED_TOKENS, ids=[f"{f}-{k}" for f, k, _ in FORGED_TOKENS])
def test_a_forged_liveliness_token_is_not_seen_and_does_not_mask_the_owners_death(login, forger, suffix, owner):
    events: list[str] = []
    watcher = login("endpoint")   # the endpoint watches lease/holder/*, the service alive/*
    watcher.liveliness().declare_subscriber(key(suffix), lambda s: events.append(str(s.kind)), history=True)
    forging = login(forger)
    forged = forging.liveliness().declare_token(key(suffix))
    time.sleep(SETTLE_S)
    assert events == [], f"{forger}'s token on {suffix} was seen"
    owned = login(owner).liveliness().declare_token(key(suffix))
    assert wait_until(lambda: len(events) == 1), f"{owner}'s own token on {suffix} was not seen"
    owned.undeclare()
    assert wait_until(lambda: len(events) == 2), f"{owner}'s token went and the forged one still holds {suffix}"
    assert events == [str(zenoh.SampleKind.PUT), str(zenoh.SampleKind.DELETE)]
    forged.undeclare()


# (asker, key, the endpoint serving it): the ask gets no reply, the service's (or sim-admin's) does
ROBOT_AND_SCENE_KEYS = [
    ("operator", "ee/cmd", "service"),
    ("operator", "lease/acquire", "service"),
    ("operator", "lease/release", "service"),
    ("operator", "sim/reset", "sim-admin"),
    ("operator", "sim/truth", "sim-admin"),
    ("perception", "ee/cmd", "service"),
    ("camera", "sim/reset", "sim-admin"),
    ("service", "sim/reset", "sim-admin"),
]


@pytest.mark.parametrize(("asker", "suffix", "allowed"), ROBOT_AND_SCENE_KEYS,
                         ids=[f"{a}-{k}" for a, k, _ in ROBOT_AND_SCENE_KEYS])
def test_only_the_service_commands_the_robot_and_only_sim_admin_resets_the_sim(login, asker, suffix, allowed):
    login("sim").declare_queryable(key(suffix), lambda q: q.reply(q.key_expr, b"ok"))
    asking, allowed_session = login(asker), login(allowed)
    time.sleep(SETTLE_S)
    assert ok_payloads(asking, key(suffix)) == []
    assert ok_payloads(allowed_session, key(suffix)) == [b"ok"]


# (forger, key, its server, a client of it): the forger's queryable is never asked, the server's answers
FORGED_QUERYABLES = [
    ("operator", "ee/cmd", "sim", "service"),
    ("operator", "lease/acquire", "franka", "service"),
    ("operator", "goal/send", "service", "operator"),
    ("operator", "models/index", "service", "operator"),
    ("operator", "status/endpoint", "sim", "service"),
    ("operator", "camera/top/info", "camera", "perception"),
    ("operator", "sim/reset", "sim", "sim-admin"),
    ("perception", "ee/cmd", "franka", "service"),
    ("camera", "status/endpoint", "sim", "service"),
    ("franka", "sim/reset", "sim", "sim-admin"),
]


@pytest.mark.parametrize(("forger", "suffix", "server", "asker"), FORGED_QUERYABLES,
                         ids=[f"{f}-{k}" for f, k, _, _ in FORGED_QUERYABLES])
def test_a_forged_queryable_never_answers(login, forger, suffix, server, asker):
    login(forger).declare_queryable(key(suffix), lambda q: q.reply(q.key_expr, b"forged"))
    asking = login(asker)
    time.sleep(SETTLE_S)
    assert ok_payloads(asking, key(suffix), timeout_s=0.5) == [], f"{forger}'s queryable on {suffix} answered"
    login(server).declare_queryable(key(suffix), lambda q: q.reply(q.key_expr, b"real"))
    time.sleep(SETTLE_S)
    assert ok_payloads(asking, key(suffix)) == [b"real"]


def test_an_operator_sends_goals_reads_feedback_models_status_and_liveliness(login):
    service, operator = login("service"), login("operator")
    for suffix in ("goal/send", "goal/cancel", "goal/result", "models/index", "models/item/*", "models/remove"):
        service.declare_queryable(key(suffix), lambda q: q.reply(q.key_expr, b"served"))
    feedback: list[bytes] = []
    operator.declare_subscriber(key("goal/**"), lambda s: feedback.append(s.payload.to_bytes()))
    poses: list[bytes] = []
    operator.declare_subscriber(key("object/pose"), lambda s: poses.append(s.payload.to_bytes()))
    alive: list[str] = []
    token = service.liveliness().declare_token(key("alive/service"))  # kept: a dropped token is undeclared
    time.sleep(SETTLE_S)  # the token is at the router first: the subscriber gets it from its history
    operator.liveliness().declare_subscriber(key("alive/*"), lambda s: alive.append(str(s.key_expr)), history=True)
    # each component answers a status/* query on its own status key (a reply on status/* is refused)
    login("sim").declare_queryable(key("status/endpoint"), lambda q: q.reply(key("status/endpoint"), b"endpoint"))
    login("perception").declare_queryable(key("status/perception"), lambda q: q.reply(q.key_expr, b"wildcard"))
    pose_publisher = login("perception").declare_publisher(key("object/pose"))
    time.sleep(SETTLE_S)
    for suffix in ("goal/send", "goal/cancel", "goal/result", "models/index", "models/item/X", "models/remove"):
        assert ok_payloads(operator, key(suffix)) == [b"served"], suffix
    service.put(key("goal/g1/feedback"), b"fb")
    pose_publisher.put(b"pose")
    assert ok_payloads(operator, key("status/*")) == [b"endpoint"]
    # (a token declared while the history is fetched can come twice)
    wait_until(lambda: feedback == [b"fb"] and poses == [b"pose"] and set(alive) == {key("alive/service")})
    assert (feedback, poses, set(alive)) == ([b"fb"], [b"pose"], {key("alive/service")})
    token.undeclare()


def test_the_service_and_the_endpoint_run_the_lockstep_clock_and_the_lease(login):
    service, sim = login("service"), login("sim")
    ticks: list[bytes] = []
    acks: list[bytes] = []
    holders: list[str] = []
    service.declare_subscriber(key("clock"), lambda s: ticks.append(s.payload.to_bytes()))
    sim.declare_subscriber(key("clock/ack"), lambda s: acks.append(s.payload.to_bytes()))
    sim.liveliness().declare_subscriber(key("lease/holder/*"), lambda s: holders.append(str(s.key_expr)), history=True)
    sim.declare_queryable(key("lease/acquire"), lambda q: q.reply(q.key_expr, b"granted"))
    clock = sim.declare_publisher(key("clock"))
    time.sleep(SETTLE_S)
    assert ok_payloads(service, key("lease/acquire")) == [b"granted"]
    holder = service.liveliness().declare_token(key("lease/holder/service"))  # kept: a dropped token is undeclared
    clock.put(b"tick")
    service.put(key("clock/ack"), b"ack")
    wait_until(lambda: ticks == [b"tick"] and acks == [b"ack"] and set(holders) == {key("lease/holder/service")})
    assert (ticks, acks, set(holders)) == ([b"tick"], [b"ack"], {key("lease/holder/service")})
    holder.undeclare()
