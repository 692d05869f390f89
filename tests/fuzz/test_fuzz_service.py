"""Property-based fuzzing of the service's queryables and its pose subscriber, against the real
processes: every request gets a reply that parses and names the problem, a refused goal is counted
and moves nothing, forged poses never reach the service's state unvalidated, no process dies and no
file appears outside the runs and store folders (the ``guarded`` fixture). Hostile single payloads that
once broke the service are in tests/service/test_reliability.py; this file generates them."""

from __future__ import annotations

import json
import time
import uuid

import pytest
from hypothesis import strategies as st
from unopush.errors import ProtocolError
from unopush.protocol import (
    CancelReply,
    ComponentStatus,
    GoalReply,
    GoalResult,
    GoalSummary,
    ModelIndex,
    ModelRemoveReply,
    ModelReply,
    ObjectPose,
    decode,
    parse_json,
)

from tests.fuzz.checks import assert_still, error_or, one_reply, truth_xyt
from tests.fuzz.conftest import PROFILES, fuzz
from tests.fuzz.strategies import RAW_BYTES, encode, mutated, payloads
from tests.service.stack import ServiceStack, goal

# the 300 kB and 100 000-deep examples make hypothesis warn about the size of their repr
pytestmark = [pytest.mark.integration, pytest.mark.filterwarnings("ignore::hypothesis.errors.HypothesisWarning")]

def counters(stack: ServiceStack) -> dict[str, int]:
    return stack.status("service")["counters"]


def cancel_and_settle(stack: ServiceStack, goal_id: str) -> None:
    """A fuzzed goal that happened to be valid: end it and wait until the robot is back at rest."""
    one_reply(stack, stack.keys.goal_cancel, encode({"schema": 1, "goal_id": goal_id}), timeout_s=15.0)
    stack.wait_result(goal_id, 30.0)


# -- goals --------------------------------------------------------------------------------------------

def goal_bases() -> st.SearchStrategy[dict]:
    learn = goal(None, reference=None, models={"source": "learn", "pushes": 10, "save_as": "fz"})
    shapes = [goal(None, reference=ref, anchor=anchor, mpc={"horizon": 5, "samples": 10, "seed": 3},
                   speed_mps=0.05, max_duration_s=60.0)
              for ref, anchor in (({"kind": "circle", "radius_m": 0.05, "clockwise": True}, "object"),
                                  ({"kind": "square", "side_m": 0.05}, "auto"),
                                  ({"kind": "letter", "letter": "R", "height_m": 0.05}, "object"),
                                  ({"kind": "waypoints", "points": [[0.0, 0.0], [0.05, 0.0, 0.1]]}, "table"))]
    by_model = goal(None, models={"source": "model", "name": "nosuchmodel"})
    analytic = goal(None, models={"source": "analytic", "spec": {"name": "X"}})
    return st.sampled_from([learn, *shapes, by_model, analytic]).map(
        lambda g: {**g, "goal_id": f"fz{uuid.uuid4().hex[:10]}"})


def goal_payloads() -> st.SearchStrategy[bytes]:
    return st.one_of(goal_bases().flatmap(lambda g: mutated(g).map(encode)), RAW_BYTES)


def check_goal(stack: ServiceStack, payload: bytes) -> None:
    before_truth, before = truth_xyt(stack), counters(stack)
    reply = decode(GoalReply, one_reply(stack, stack.keys.goal_send, payload, timeout_s=10.0))
    after = counters(stack)
    if reply.accepted:
        assert after["goals_accepted"] == before["goals_accepted"] + 1
        cancel_and_settle(stack, reply.goal_id)
        return
    assert reply.code != "accepted" and reply.reason.strip(), reply
    assert after["goals_rejected"] == before["goals_rejected"] + 1, (reply, before, after)
    assert after["goals_accepted"] == before["goals_accepted"]
    assert_still(before_truth, truth_xyt(stack))
    assert stack.status("service")["detail"]["active_goal"] is None


@pytest.mark.parametrize("profile", PROFILES)
def test_fuzzed_goals_are_refused_with_a_reason_and_move_nothing(guarded, profile):
    fuzz(goal_payloads(), lambda p: check_goal(guarded, p), profile, 80)


# -- cancel, result, status ---------------------------------------------------------------------------

def check_cancel(stack: ServiceStack, payload: bytes) -> None:
    reply = error_or(CancelReply, one_reply(stack, stack.keys.goal_cancel, payload))
    if reply is not None:  # nothing runs: nothing is cancelled, and the reply says so
        assert reply.cancelled == [] and reply.reason.strip(), reply


@pytest.mark.parametrize("profile", PROFILES)
def test_fuzzed_cancels_get_a_reply_naming_the_problem(guarded, profile):
    base = {"schema": 1, "goal_id": "fzcancel"}
    fuzz(payloads(base), lambda p: check_cancel(guarded, p), profile, 30)


def check_result(stack: ServiceStack, payload: bytes) -> None:
    reply = one_reply(stack, stack.keys.goal_result_query, payload)
    if "error" in reply or "status" in reply:  # a status: the result of a fuzzed goal that happened to be valid
        error_or(GoalResult, reply)
    else:
        GoalSummary.model_validate(reply)


@pytest.mark.parametrize("profile", PROFILES)
def test_fuzzed_result_requests_get_a_reply_naming_the_problem(guarded, profile):
    base = {"schema": 1, "goal_id": "fzresult", "wait": True}
    fuzz(payloads(base), lambda p: check_result(guarded, p), profile, 30)


def check_status(stack: ServiceStack, payload: bytes) -> None:
    decode(ComponentStatus, one_reply(stack, stack.keys.status("service"), payload))  # the payload is ignored


@pytest.mark.parametrize("profile", PROFILES)
def test_fuzzed_status_queries_get_the_status(guarded, profile):
    fuzz(payloads({"schema": 1}), lambda p: check_status(guarded, p), profile, 15)


# -- model store --------------------------------------------------------------------------------------

def model_request_payloads() -> st.SearchStrategy[bytes]:
    names = st.sampled_from(["fz", "nosuchmodel", "..", ".", "a.b", "x" * 64, "fz.json", "-"])
    return st.one_of(names.flatmap(lambda n: mutated({"schema": 1, "name": n}).map(encode)),
                     names.map(lambda n: encode({"schema": 1, "name": n})), RAW_BYTES)


def check_model_item(stack: ServiceStack, payload: bytes) -> None:
    reply = error_or(ModelReply, one_reply(stack, stack.keys.model("fz"), payload))
    assert reply is None or reply.summary.name, reply


def check_model_remove(stack: ServiceStack, payload: bytes) -> None:
    reply = error_or(ModelRemoveReply, one_reply(stack, stack.keys.models_remove, payload))
    assert reply is None or reply.removed or reply.reason.strip(), reply


def check_models_index(stack: ServiceStack, payload: bytes) -> None:
    decode(ModelIndex, one_reply(stack, stack.keys.models_index, payload))  # the payload is ignored


@pytest.mark.parametrize("profile", PROFILES)
def test_fuzzed_model_requests_get_a_reply_naming_the_problem(guarded, profile):
    fuzz(model_request_payloads(), lambda p: check_model_item(guarded, p), profile, 30)
    fuzz(model_request_payloads(), lambda p: check_model_remove(guarded, p), profile, 30)
    fuzz(payloads({"schema": 1}), lambda p: check_models_index(guarded, p), profile, 15)


# -- object/pose: forged and malformed poses published to the service ----------------------------------

POSE_BASE = {"schema": 1, "seq": 1, "stamp_s": 1.0, "publish_wall_s": 1.0, "x": 0.01, "y": -0.1, "theta": 0.2,
             "tag_id": 3, "object": "X", "source": "perception", "quality": {"ok": True, "reason": "",
                                                                              "decision_margin": 50.0}}


def check_pose(stack: ServiceStack, payload: bytes) -> None:
    stack.session.put(stack.keys.object_pose, payload)
    time.sleep(0.005)  # let it arrive before the status is read
    held = stack.status("service")["detail"]["pose"]
    assert held is not None
    decode(ObjectPose, held)  # whatever the service holds is a whole, valid, finite pose
    try:
        sent = parse_json(payload)
    except ProtocolError:
        return
    # compared as JSON text: as dicts, true == 1 and 1.0 == 1
    if isinstance(sent, dict) and json.dumps(held, sort_keys=True) == json.dumps(sent, sort_keys=True):
        decode(ObjectPose, payload)  # it holds exactly what was sent: then what was sent was valid


@pytest.mark.parametrize("profile", PROFILES)
def test_forged_and_malformed_poses_never_reach_the_service_unvalidated(guarded, profile):
    fuzz(payloads(POSE_BASE), lambda p: check_pose(guarded, p), profile, 40)
    guarded.reset()  # the sim's true pose back in the service before the next test
