"""The fault suite's measured figures: each test records what it measured beside its bound, the
session prints them as one table at the end (and, with ``UNOPUSH_FAULT_FIGURES=FILE``, writes them as
JSON), so a run shows how far every reaction is from its limit, not only that it passed."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from unopush.service.model_store import atomic_write_bytes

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
    atomic_write_bytes(path, json.dumps({"faults": [asdict(f) | {"within": f.within} for f in RECORDED]},
                                        indent=1).encode())
