"""Showing a goal's feedback on stderr: a redrawn bar on a terminal, a line every few seconds in a log,
JSON lines with ``--json``; every feedback message as one JSON line (NDJSON, no throttling) with
``--feedback``.

While exploring the line says how many of the random pushes are done (``pushes 3/10``); the tracking
error exists only once tracking has started. Bar and lines end with the phase's elapsed time and, once
its progress allows an estimate, the time left (``12 s, ETA 40 s``).
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from typing import TextIO

from unopush.protocol import GoalFeedback

REDRAW_EVERY_S = 0.1   # a terminal: at most 10 redraws a second
LINE_EVERY_S = 5.0     # a log file or pipe: one line every 5 s, and one at every change of state
BAR_WIDTH = 30


ETA_AFTER = 0.02  # the progress fraction (tracking) from which the time left is estimated


def phase_fraction(fb: GoalFeedback, total_pushes: int | None) -> float | None:
    """How much of the current phase is done (0..1), None if unknown."""
    if fb.state == "tracking":
        return float(fb.progress)
    if fb.state == "exploring" and total_pushes:
        return min(fb.pushes / total_pushes, 1.0)
    return None


def timing_text(elapsed_s: float, fraction: float | None) -> str:
    """``12 s`` or ``12 s, ETA 40 s`` (the time left at the phase's mean rate so far)."""
    text = f"{elapsed_s:.0f} s"
    if fraction is not None and ETA_AFTER <= fraction < 1.0:
        text += f", ETA {elapsed_s * (1.0 - fraction) / fraction:.0f} s"
    return text


def feedback_text(fb: GoalFeedback, total_pushes: int | None = None) -> str:
    if fb.state == "exploring":
        done = f"{fb.pushes}/{total_pushes}" if total_pushes else f"{fb.pushes}"
        return f"exploring  pushes {done}"
    if fb.state == "tracking":
        filled = int(round(fb.progress * BAR_WIDTH))
        bar = "#" * filled + "-" * (BAR_WIDTH - filled)
        return (f"tracking   [{bar}] {fb.progress * 100:5.1f}%  error {fb.error_mm:6.2f} mm  "
                f"MAE {fb.mae_mm:5.2f} mm  pushes {fb.pushes}")
    return fb.state


class ProgressPrinter:
    """A feedback callback. ``style``: "auto" (a bar on a TTY, lines otherwise), "bar", "lines", "json"
    (throttled like lines), "ndjson" (every message)."""

    def __init__(self, total_pushes: int | None = None, style: str = "auto", stream: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic):
        self.stream = stream or sys.stderr
        if style == "auto":
            style = "bar" if _is_tty(self.stream) else "lines"
        self.style = style
        self.total_pushes = total_pushes
        self.clock = clock
        self._last_s: float | None = None
        self._last_state: str | None = None
        self._phase_start_s: float | None = None
        self._width = 0

    def __call__(self, fb: GoalFeedback) -> None:
        now = self.clock()
        if self.style == "ndjson":  # every message, for programs
            self.stream.write(json.dumps(fb.to_dict()) + "\n")
            self.stream.flush()
            return
        changed = fb.state != self._last_state
        if changed:
            self._phase_start_s = now
        every = REDRAW_EVERY_S if self.style == "bar" else LINE_EVERY_S
        if not changed and self._last_s is not None and now - self._last_s < every:
            return
        if self.style == "bar" and changed and self._width:
            self.stream.write("\n")  # keep the last line of the previous phase
            self._width = 0
        self._last_s, self._last_state = now, fb.state
        if self.style == "json":
            self.stream.write(json.dumps(fb.to_dict()) + "\n")
        elif self.style == "lines":
            self.stream.write(self._text(fb, now) + "\n")
        else:
            text = self._text(fb, now)
            self.stream.write("\r" + text.ljust(self._width))
            self._width = len(text)
        self.stream.flush()

    def _text(self, fb: GoalFeedback, now: float) -> str:
        elapsed = now - (self._phase_start_s if self._phase_start_s is not None else now)
        return f"{feedback_text(fb, self.total_pushes)}  {timing_text(elapsed, phase_fraction(fb, self.total_pushes))}"

    def close(self) -> None:
        """End a redrawn line (call once the goal has ended)."""
        if self.style == "bar" and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0


def _is_tty(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
