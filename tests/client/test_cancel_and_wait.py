"""cancel_and_wait repeats the cancel while the goal still runs: the service can miss one (Python
3.11's asyncio.wait_for swallows a cancellation that meets a completed wait), and Ctrl-C must still
end the goal."""

from __future__ import annotations

from unopush.client.api import UnoPushClient
from unopush.errors import GoalNotActive, NoAnswer
from unopush.protocol import GoalResult

RESULT = GoalResult(goal_id="g1", status="canceled", reason="canceled by a client")


class MissedOnce(UnoPushClient):
    """The first cancel is acknowledged but lost: no result follows it; the second one works."""

    def __init__(self) -> None:
        super().__init__(environ={})
        self.cancels = 0

    def cancel(self, goal_id=None, timeout_s=8.0):
        self.cancels += 1
        if self.cancels > 2:
            raise GoalNotActive(goal_id)
        return [goal_id]

    def result(self, goal_id, *, wait=False, timeout_s=5.0):
        if self.cancels < 2:
            raise NoAnswer("still running")
        return RESULT


class NeverEnds(MissedOnce):
    def result(self, goal_id, *, wait=False, timeout_s=5.0):
        raise NoAnswer("still running")


def test_a_missed_cancel_is_sent_again():
    client = MissedOnce()
    assert client.cancel_and_wait("g1", timeout_s=10.0) == RESULT
    assert client.cancels == 2


def test_a_goal_that_never_ends_gives_none_within_the_budget():
    client = NeverEnds()
    assert client.cancel_and_wait("g1", timeout_s=1.2) is None
    assert client.cancels >= 2
