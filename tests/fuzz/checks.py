"""Checks shared by the fuzz tests: one reply that parses, and a ground truth that did not move."""

from __future__ import annotations

from unopush.protocol import ErrorReply, decode

from tests.service.stack import ServiceStack

TRUTH_TOL = 1e-6  # m, rad: an idle lockstep sim does not step, so its ground truth is exactly still


def one_reply(stack: ServiceStack, key: str, payload: bytes | None, timeout_s: float = 5.0) -> dict:
    replies = stack.get_json(key, payload, timeout_s)
    assert len(replies) == 1, f"{len(replies)} replies on {key} to {payload[:200]!r}"
    return replies[0]


def error_or(model, reply: dict):
    """``reply`` parsed as ``model``, or as an ErrorReply that names the problem (returned as None)."""
    if "error" in reply:
        err = decode(ErrorReply, reply)
        assert err.error.strip(), reply
        return None
    return decode(model, reply)


def truth_xyt(stack: ServiceStack) -> tuple[str, float, float, float]:
    t = stack.truth()
    return t["object"], t["x"], t["y"], t["theta"]


def assert_still(before: tuple, after: tuple) -> None:
    moved = [abs(a - b) for a, b in zip(before[1:], after[1:], strict=True)]
    assert before[0] == after[0] and max(moved) <= TRUTH_TOL, (before, after)
