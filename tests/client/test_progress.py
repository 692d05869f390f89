"""Feedback on stderr: redrawn at most 10 times a second on a terminal, a line every few seconds in a
log, pushes done/total while exploring (no tracking error yet), JSON lines with --json."""

from __future__ import annotations

import io
import json

from unopush.client.progress import LINE_EVERY_S, ProgressPrinter
from unopush.protocol import GoalFeedback

RATE_HZ = 20.0


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def feedback(tick: int, state: str, pushes: int) -> GoalFeedback:
    return GoalFeedback(goal_id="g1", state=state, tick=tick, pushes=pushes, progress=min(tick / 1000, 1.0),
                        error_mm=1.5, mae_mm=1.2, pose=[0.0, 0.0, 0.0], compute_ms=1.0)


def drive(printer: ProgressPrinter, clock: FakeClock, seconds: float) -> None:
    """A 20 Hz goal: exploring 10 pushes for the first half, tracking for the rest."""
    ticks = int(seconds * RATE_HZ)
    for tick in range(ticks):
        clock.now = tick / RATE_HZ
        exploring = tick < ticks // 2
        printer(feedback(tick, "exploring" if exploring else "tracking", min(tick * 20 // ticks, 10)))
    printer.close()


def test_a_log_gets_a_line_every_few_seconds_and_no_redraws():
    stream, clock = io.StringIO(), FakeClock()
    drive(ProgressPrinter(10, stream=stream, clock=clock), clock, 57.0)
    lines = stream.getvalue().splitlines()
    assert "\r" not in stream.getvalue()
    assert len(lines) <= 57.0 / LINE_EVERY_S + 3  # plus the change of state
    assert len(stream.getvalue()) < 2000          # was 48 KB of redraws for a 57 s learn
    exploring = [line for line in lines if line.startswith("exploring")]
    assert exploring and all("error" not in line for line in exploring)
    assert exploring[-1].endswith("/10") and exploring[0] == "exploring  pushes 0/10"
    assert any(line.startswith("tracking") and "error" in line for line in lines)


def test_a_terminal_is_redrawn_at_most_ten_times_a_second():
    stream, clock = Terminal(), FakeClock()
    drive(ProgressPrinter(10, stream=stream, clock=clock), clock, 10.0)
    redraws = stream.getvalue().count("\r")
    assert 50 <= redraws <= 10.0 * 10 + 2
    assert stream.getvalue().endswith("\n")


def test_json_lines_are_feedback_messages():
    stream, clock = io.StringIO(), FakeClock()
    drive(ProgressPrinter(10, style="json", stream=stream, clock=clock), clock, 20.0)
    messages = [json.loads(line) for line in stream.getvalue().splitlines()]
    assert messages and {m["state"] for m in messages} == {"exploring", "tracking"}
    assert all(m["goal_id"] == "g1" for m in messages)
