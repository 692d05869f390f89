"""The fault suite's measured figures: each test records what it measured beside its bound, the
session prints them as one table at the end (and, with ``UNOPUSH_FAULT_FIGURES=FILE``, writes them as
JSON), so a run shows how far every reaction is from its limit, not only that it passed."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

ENV_FILE = "UNOPUSH_FAULT_FIGURES"


@dataclass(frozen=True)
class Figure:
    fault: str
    measured: float
    bound: float
    unit: str

    @property
    def within(self) -> bool:
        return self.measured <= self.bound


RECORDED: list[Figure] = []


def record(fault: str, measured: float, bound: float, unit: str = "s") -> Figure:
    figure = Figure(fault, float(measured), float(bound), unit)
    RECORDED.append(figure)
    return figure


def table_lines() -> list[str]:
    lines = [f"{'fault':<58} {'measured':>10} {'bound':>8}"]
    for f in RECORDED:
        mark = "" if f.within else "  OVER"
        lines.append(f"{f.fault:<58} {f.measured:>8.3f} {f.unit:<1} {f.bound:>6.3f} {f.unit}{mark}")
    return lines


def write_json(path: Path) -> None:
    """Atomically: a temp file in the same folder, fsync, rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    data = json.dumps({"faults": [asdict(f) | {"within": f.within} for f in RECORDED]}, indent=1).encode()
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
