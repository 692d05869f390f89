"""The shared lease/command guard on its logic alone (no Zenoh, a fake clock)."""

from __future__ import annotations

import threading

import pytest
from unopush.core.workspace import Workspace
from unopush.endpoint import CommandGuard, GuardLimits, outside_reason
from unopush.protocol import EeCommand, LeaseRequest

GRACE_S = 2.0
SECRET = "5ec2e7" * 5 + "ab"  # every lease of the guard fixture (the real guard draws 128 random bits)


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def clock():
    return FakeClock()


@pytest.fixture
def guard(clock):
    lim = GuardLimits(workspace=Workspace.rectangle((-0.2, 0.2), (-0.3, 0.3)), speed_limit_mps=0.1,
                      max_path_length_m=1.0, lease_token_grace_s=GRACE_S)
    return CommandGuard(lim, clock=clock, new_secret=lambda: SECRET)


def lease(client: str = "a", secret: str | None = SECRET) -> bytes:
    return LeaseRequest(client_id=client, lease=secret).to_bytes()


def cmd(seq: int, client: str = "a", kind: str = "path", points=((0.0, 0.0),), speed: float = 0.05,
        sent: float | None = None, secret: str = SECRET) -> bytes:
    return EeCommand(seq=seq, client_id=client, lease=secret, kind=kind, points=[list(p) for p in points],
                     speed_mps=speed, sent_wall_s=sent).to_bytes()


def held(guard: CommandGuard, client: str = "a") -> CommandGuard:
    assert guard.acquire(lease(client)).granted
    guard.token(client, alive=True)
    return guard


def test_acquire_free_same_and_other(guard):
    r = guard.acquire(lease("a", secret=None))
    assert r.granted and r.holder == "a" and r.lease == SECRET
    assert guard.acquire(lease("a")).granted  # a renewal with the secret
    r = guard.acquire(lease("b"))
    assert not r.granted and r.reason == "held by a" and r.holder == "a" and r.lease is None
    assert "not valid" in guard.acquire(b"{").reason


def test_claiming_the_holders_id_without_its_secret_gets_nothing(guard):
    held(guard)
    assert guard.check(cmd(5)).accepted
    for secret in ("", "0" * 32, SECRET[:-1]):
        forged = guard.check(cmd(10**9, secret=secret))
        assert not forged.accepted and forged.reason == "not the holder"
        again = guard.acquire(lease("a", secret=secret or None))
        assert not again.granted and again.reason == "held by a"
        assert guard.release(lease("a", secret=secret or None)).reason == "not the holder"
    assert guard.holder == "a" and guard.view().last_seq == 5  # the forged seq left no trace
    assert guard.check(cmd(6)).accepted


def test_every_new_lease_has_its_own_unguessable_secret():
    g = CommandGuard(GuardLimits(workspace=Workspace.rectangle((-0.2, 0.2), (-0.3, 0.3))))
    first = g.acquire(lease("a", secret=None)).lease
    assert g.release(lease("a", secret=first)).reason == "released"
    second = g.acquire(lease("a", secret=None)).lease
    assert first != second and len(first) == len(second) == 32 and int(first, 16) >= 0


def test_release_only_by_holder_and_reports_loss(guard):
    held(guard)
    r = guard.release(lease("b"))
    assert not r.granted and r.reason == "not the holder" and guard.holder == "a"
    assert not guard.take_lease_lost()
    assert guard.release(lease("a")).reason == "released"
    assert guard.holder is None
    assert guard.take_lease_lost() == {"a"} and not guard.take_lease_lost()  # once per loss


def test_token_delete_of_holder_frees_lease(guard):
    held(guard)
    guard.token("b", alive=False)  # someone else's token: no effect
    assert guard.holder == "a" and not guard.take_lease_lost()
    guard.token("a", alive=False)
    assert guard.holder is None and guard.take_lease_lost() == {"a"}


def test_grace_period_for_a_new_holders_token(guard, clock):
    assert guard.acquire(lease("a")).granted  # no token yet
    clock.t += GRACE_S - 0.1
    assert not guard.take_lease_lost() and guard.holder == "a"
    clock.t += 0.2
    assert guard.take_lease_lost() == {"a"} and guard.holder is None
    assert guard.acquire(lease("b")).granted
    guard.token("b", alive=True)
    clock.t += 10 * GRACE_S
    assert not guard.take_lease_lost() and guard.holder == "b"


def test_accept_echo_and_seq_monotonic(guard):
    held(guard)
    got = []
    r = guard.check(cmd(5, sent=12.5), on_accept=got.append)
    assert r.accepted and r.seq == 5 and [c.seq for c in got] == [5]
    v = guard.view()
    assert (v.last_seq, v.last_sent_wall_s, v.holder) == (5, 12.5, "a")
    for seq in (5, 4):
        r = guard.check(cmd(seq), on_accept=got.append)
        assert not r.accepted and r.reason == f"seq {seq} not after 5"
    assert guard.check(cmd(6, kind="stop", points=())).accepted
    assert len(got) == 1 and guard.counters() == {"commands": 2, "refusals": 2}


def test_new_holder_starts_a_fresh_seq_history(guard):
    held(guard)
    assert guard.check(cmd(10)).accepted
    guard.release(lease("a"))
    held(guard, "b")
    assert guard.check(cmd(1, client="b")).accepted


@pytest.mark.parametrize("payload, reason", [
    (cmd(1, points=((0.3, 0.0),)), "outside workspace on x"),
    (cmd(1, points=((0.0, -0.31),)), "outside workspace on y"),
    (cmd(1, speed=0.2), "speed 0.2 above limit 0.1"),
    (cmd(1, speed=0.0), "speed must be positive"),
    (cmd(1, points=()), "path needs at least one point"),
    (cmd(1, points=((-0.2, -0.3), (0.2, -0.3), (0.2, 0.3), (-0.2, 0.3))), "path length 1.400 m above limit 1"),
    (cmd(1, client="b"), "not the holder"),
    (b"{not json", "not valid JSON"),
    (b'{"schema": 1, "seq": 7, "client_id": "a", "kind": "path", "bogus": 1}', "bogus"),
])
def test_refusals_with_exact_reasons(guard, payload, reason):
    held(guard)
    got = []
    r = guard.check(payload, on_accept=got.append)
    assert not r.accepted and reason in r.reason, r.reason
    assert not got and guard.refusals == 1
    v = guard.view()
    assert v.refused_since_accept and reason in v.refusal_reason and v.last_seq is None


def test_malformed_reply_carries_seq_when_readable(guard):
    held(guard)
    assert guard.check(b'{"schema": 1, "seq": 7, "client_id": "a", "kind": "jump"}').seq == 7
    assert guard.check(b"[]").seq == -1


def test_no_holder_refuses(guard):
    assert guard.check(cmd(1)).reason == "not the holder"


def test_overlay_of_refusals_on_the_motion_status(guard):
    held(guard)
    assert guard.view().overlay("moving", "") == ("moving", "")
    guard.check(cmd(1, speed=1.0))
    v = guard.view()
    assert v.overlay("moving", "") == ("moving", "refused: speed 1 above limit 0.1")
    assert v.overlay("done", "") == ("refused", "speed 1 above limit 0.1")
    guard.check(cmd(2))
    assert guard.view().overlay("moving", "") == ("moving", "")


def test_concurrent_checks_enqueue_in_seq_order(guard):
    held(guard)
    got: list[int] = []
    payloads = [cmd(i) for i in range(1, 401)]
    it = iter(payloads)
    lock = threading.Lock()

    def work() -> None:
        while True:
            with lock:
                p = next(it, None)
            if p is None:
                return
            guard.check(p, on_accept=lambda c: got.append(c.seq))

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert got == sorted(got) and len(got) + guard.refusals == 400


def test_a_new_holder_is_not_confused_with_the_lost_one(guard):
    held(guard)
    guard.release(lease("a"))
    held(guard, "b")  # before the endpoint thread looked
    assert guard.check(cmd(1, client="b")).accepted
    assert guard.take_lease_lost() == {"a"} and guard.holder == "b"


def test_points_on_the_workspace_boundary_are_accepted(guard):
    held(guard)
    corners = ((-0.2, -0.3), (0.2, -0.3), (0.2, 0.3))
    assert guard.check(cmd(1, points=corners)).accepted


@pytest.mark.parametrize("point, reason", [
    ((0.05, 0.05), None),
    ((0.1, 0.1), None),                        # on the hypotenuse
    ((0.15, 0.1), "outside workspace"),        # within the bounds, beyond the hypotenuse
    ((0.25, 0.0), "outside workspace on x"),   # beyond the bounds: the axis is named as for a rectangle
    ((0.0, -0.01), "outside workspace on y"),
])
def test_polygon_workspace_refusals(point, reason):
    triangle = Workspace.polygon([(0.0, 0.0), (0.2, 0.0), (0.0, 0.2)])
    assert outside_reason(triangle, *point) == reason
