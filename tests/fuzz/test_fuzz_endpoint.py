"""Property-based fuzzing of the sim endpoint's queryables (``ee/cmd``, ``lease/acquire``,
``lease/release``, ``sim/reset``) against the real sim process: every request gets a reply that parses
and names the problem, refusals are counted exactly, a refused command or reset changes neither the
ground truth nor the arm, and no process dies (the ``guarded`` fixture). The single hostile payloads that
once broke the endpoint are in tests/service/test_reliability.py; this file generates them."""

from __future__ import annotations

import queue
import time

import pytest
from hypothesis import strategies as st
from unopush.protocol import Clock, ClockAck, EeCommandReply, LeaseReply, SimResetReply, decode
from unopush_sim.spec import builtin_spec_data

from tests.fuzz.checks import assert_still, one_reply, truth_xyt
from tests.fuzz.conftest import PROFILES, fuzz
from tests.fuzz.strategies import RAW_BYTES, encode, mutated, payloads
from tests.service.stack import ServiceStack

# the 300 kB and 100 000-deep examples make hypothesis warn about the size of their repr
pytestmark = [pytest.mark.integration, pytest.mark.filterwarnings("ignore::hypothesis.errors.HypothesisWarning")]

FUZZER = "fuzzer"
ARM_TOL_M = 1e-4        # the tip of an arm at rest, between two readings
COUNTER_WAIT_S = 20.0   # the sim's 1 Hz status waits for the tick to end (an unacked holder's tick: 10 s)


class Holder:
    """The fuzzer holding the lease (with its liveliness token), tallying the replies to its commands."""

    def __init__(self, stack: ServiceStack):
        self.stack = stack
        self.token = stack.session.liveliness().declare_token(stack.keys.lease_token(FUZZER))
        reply = decode(LeaseReply, one_reply(stack, stack.keys.lease_acquire,
                                             encode({"schema": 1, "client_id": FUZZER})))
        assert reply.granted, reply
        self.lease: str = reply.lease
        self.seq = 0
        self.accepted = self.refused = 0

    def command(self, **over) -> dict:
        self.seq += 1
        return {"schema": 1, "seq": self.seq, "client_id": FUZZER, "lease": self.lease, **over}

    def send(self, payload: bytes) -> EeCommandReply:
        reply = decode(EeCommandReply, one_reply(self.stack, self.stack.keys.ee_cmd, payload))
        if reply.accepted:
            self.accepted += 1
            self.seq = max(self.seq, reply.seq)
        else:
            self.refused += 1
            assert reply.reason.strip(), reply
        return reply

    def release(self) -> None:
        reply = decode(LeaseReply, one_reply(self.stack, self.stack.keys.lease_release,
                                             encode({"schema": 1, "client_id": FUZZER, "lease": self.lease})))
        assert reply.reason == "released", reply
        self.token.undeclare()


def endpoint_counters(stack: ServiceStack) -> dict[str, int]:
    return stack.status("endpoint")["counters"]


def settled_counters(stack: ServiceStack) -> dict[str, int]:
    """The endpoint's counters once its (once a tick) status has caught up: two equal readings."""
    last = endpoint_counters(stack)
    while True:
        time.sleep(1.2)
        seen = endpoint_counters(stack)
        if seen["commands"] == last["commands"] and seen["refusals"] == last["refusals"]:
            return seen
        last = seen


def wait_counters(stack: ServiceStack, expected: dict[str, int], timeout_s: float = COUNTER_WAIT_S) -> dict[str, int]:
    deadline = time.monotonic() + timeout_s
    while True:
        seen = {k: endpoint_counters(stack)[k] for k in expected}
        if seen == expected or time.monotonic() > deadline:
            return seen
        time.sleep(0.3)


# -- ee/cmd -------------------------------------------------------------------------------------------

def command_bases(holder: Holder) -> st.SearchStrategy[dict]:
    """Valid commands of the holder (fresh seq each): a path inside the workspace, a stop, a safe."""
    path = {"kind": "path", "points": [[-0.02, -0.1], [0.0, -0.1]], "speed_mps": 0.05, "tick": 1,
            "sent_wall_s": 1.0}
    return st.sampled_from([path, {"kind": "stop"}, {"kind": "safe"}]).map(lambda over: holder.command(**over))


def check_command(holder: Holder, payload: bytes) -> None:
    reply = holder.send(payload)
    if reply.accepted:  # a fuzzed command that happened to be valid: stop the arm before it moves
        assert holder.send(encode(holder.command(kind="stop"))).accepted


@pytest.mark.parametrize("profile", PROFILES)
def test_fuzzed_commands_are_refused_counted_and_move_nothing(guarded, profile):
    stack = guarded
    counts0 = settled_counters(stack)
    arm0, truth0 = stack.ee_state()["position"], truth_xyt(stack)
    holder = Holder(stack)
    strategy = st.one_of(command_bases(holder).flatmap(lambda c: mutated(c).map(encode)), RAW_BYTES)
    try:
        fuzz(strategy, lambda p: check_command(holder, p), profile, 80)
    finally:
        holder.release()
    expected = {"commands": counts0["commands"] + holder.accepted, "refusals": counts0["refusals"] + holder.refused}
    assert wait_counters(stack, expected) == expected  # every refusal counted, nothing else accepted
    arm = stack.ee_state()["position"]
    assert max(abs(a - b) for a, b in zip(arm, arm0, strict=True)) <= ARM_TOL_M, (arm0, arm)
    assert_still(truth0, truth_xyt(stack))


# -- lease/acquire and lease/release ------------------------------------------------------------------

def check_acquire(stack: ServiceStack, payload: bytes) -> None:
    reply = decode(LeaseReply, one_reply(stack, stack.keys.lease_acquire, payload))
    if reply.granted:  # a fuzzed request that happened to be valid: give the lease back at once
        release = encode({"schema": 1, "client_id": reply.holder, "lease": reply.lease})
        assert decode(LeaseReply, one_reply(stack, stack.keys.lease_release, release)).reason == "released"
    else:
        assert reply.reason.strip(), reply


def check_foreign_release(stack: ServiceStack, holder: Holder, payload: bytes) -> None:
    reply = decode(LeaseReply, one_reply(stack, stack.keys.lease_release, payload))
    assert reply.reason != "released", payload  # the fuzzed releases never carry the holder's secret
    assert not reply.granted and reply.reason.strip(), reply
    again = decode(LeaseReply, one_reply(stack, stack.keys.lease_acquire,
                                         encode({"schema": 1, "client_id": FUZZER, "lease": holder.lease})))
    assert again.granted and again.lease == holder.lease, again  # still the holder, same secret


@pytest.mark.parametrize("profile", PROFILES)
def test_fuzzed_lease_requests_get_a_reason_and_never_take_the_lease_from_its_holder(guarded, profile):
    stack = guarded
    fuzz(payloads({"schema": 1, "client_id": "fzclient"}), lambda p: check_acquire(stack, p), profile, 30)
    holder = Holder(stack)
    try:
        base = {"schema": 1, "client_id": FUZZER, "lease": "0" * 32}
        fuzz(payloads(base), lambda p: check_foreign_release(stack, holder, p), profile, 30)
    finally:
        holder.token.undeclare()
        time.sleep(0.2)  # the token's DELETE frees the lease


# -- sim/reset ----------------------------------------------------------------------------------------

def reset_bases() -> st.SearchStrategy[dict]:
    by_name = {"schema": 1, "object": "X", "pose": [-0.02, -0.15, 0.0], "seed": 1}
    by_spec = {"schema": 1, "spec": builtin_spec_data("B"), "pose": [0.0, -0.1, 0.5]}
    return st.sampled_from([by_name, by_spec])


def check_reset(stack: ServiceStack, payload: bytes) -> None:
    before = truth_xyt(stack)
    reply = decode(SimResetReply, one_reply(stack, stack.keys.sim_reset, payload, timeout_s=15.0))
    if reply.ok:
        assert reply.object and reply.pose is not None, reply
        return
    assert reply.reason.strip(), reply
    assert_still(before, truth_xyt(stack))  # a refused reset touched nothing


@pytest.mark.parametrize("profile", PROFILES)
def test_fuzzed_resets_are_refused_with_a_reason_before_the_scene_changes(guarded, profile):
    strategy = st.one_of(reset_bases().flatmap(lambda r: mutated(r).map(encode)), RAW_BYTES)
    try:
        fuzz(strategy, lambda p: check_reset(guarded, p), profile, 40)
    finally:
        guarded.reset()  # the stack's object back where the other tests expect it


# -- regressions found by the fuzzing -----------------------------------------------------------------

def step_one_tick(stack: ServiceStack) -> None:
    """Ack the tick the sim announces (as a lockstep client would): it steps once, then idles again."""
    ticks: queue.Queue = queue.Queue()
    sub = stack.session.declare_subscriber(stack.keys.clock, lambda s: ticks.put(decode(Clock, s.payload.to_bytes())))
    try:
        tick = ticks.get(timeout=5.0).tick
    finally:
        sub.undeclare()
    stack.session.put(stack.keys.clock_ack, ClockAck(tick=tick, client_id=FUZZER).to_bytes())


def test_the_endpoint_status_counts_refusals_made_while_the_sim_idles(guarded):
    """Found by the slow ee/cmd profile: once the sim had stepped, its status/endpoint answered with the
    snapshot of its last stepped tick, since an idle lockstep sim skipped its heartbeat; refusals made
    while it idled never showed in the counters."""
    stack = guarded
    step_one_tick(stack)
    before = settled_counters(stack)["refusals"]
    forged = encode({"schema": 1, "seq": 1, "client_id": FUZZER, "kind": "stop"})  # no lease: not the holder
    assert decode(EeCommandReply, one_reply(stack, stack.keys.ee_cmd, forged)).reason == "not the holder"
    expected = {"refusals": before + 1}
    assert wait_counters(stack, expected, timeout_s=3.0) == expected
