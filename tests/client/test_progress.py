"""Feedback on stderr: redrawn at most 10 times a second on a terminal, a line every few seconds in a
log, pushes done/total while exploring (no tracking error yet), JSON lines with --json."""

from __future__ import annotations

import io
import json

from unopush.client.progress import LINE_EVERY_S, ProgressPrinter, timing_text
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
    assert "/10  " in exploring[-1] and exploring[0] == "exploring  pushes 0/10  0 s"
    assert any(line.startswith("tracking") and "error" in line for line in lines)
    assert any("ETA" in line for line in exploring)  # elapsed time and the time left of the phase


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


def test_ndjson_is_every_feedback_message_unthrottled():
    stream, clock = io.StringIO(), FakeClock()
    drive(ProgressPrinter(10, style="ndjson", stream=stream, clock=clock), clock, 5.0)
    messages = [json.loads(line) for line in stream.getvalue().splitlines()]
    assert [m["tick"] for m in messages] == list(range(int(5.0 * RATE_HZ)))


def test_the_time_left_is_the_mean_rate_so_far():
    assert timing_text(12.4, None) == "12 s"
    assert timing_text(10.0, 0.01) == "10 s"        # too early to tell
    assert timing_text(10.0, 0.25) == "10 s, ETA 30 s"
    assert timing_text(40.0, 1.0) == "40 s"
