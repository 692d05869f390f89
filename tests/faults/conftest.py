"""Prints the fault suite's figures (tests/faults/figures.py) after the run."""

from __future__ import annotations

import os
from pathlib import Path

from tests.faults import figures


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    if not figures.RECORDED:
        return
    terminalreporter.section("fault figures (measured vs bound)")
    for line in figures.table_lines():
        terminalreporter.write_line(line)
    target = os.environ.get(figures.ENV_FILE)
    if target:
        figures.write_json(Path(target))
