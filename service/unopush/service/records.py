"""Run records: every goal leaves ``runs/<goal id>/`` with ``run.mcap`` (which Foxglove opens: the
channels of ``record_channels``, docs/records.md), ``result.json`` and ``path.png`` (reference vs.
actual path).

``run.mcap`` is written while the goal runs, by the record's writer thread (``record_writer``):
:meth:`RunRecord.log` only queues a message, the thread converts and writes it and flushes at least
once a second, so a killed service leaves a readable record up to its last second. The result
closes it (complete); ``result.json`` and ``path.png`` are then written atomically. A released
record keeps nothing in memory. The folder of a goal is always a direct child of the runs folder
(:func:`run_folder`).
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from unopush.core.workspace import Workspace
from unopush.errors import ProtocolError
from unopush.service import run_plot
from unopush.service.model_store import atomic_write_bytes
from unopush.service.record_metadata import dumps_values, run_metadata
from unopush.service.record_writer import FLUSH_S, HANDLERS, RecordWriter

if TYPE_CHECKING:
    from unopush.protocol import Goal
    from unopush.service.context import GoalContext
    from unopush.service.goal_config import GoalController

log = logging.getLogger(__name__)

TOPICS = tuple(HANDLERS)  # what RunRecord.log accepts
# the fields of a topic's messages RunRecord keeps for the run plot (the time axis and the object's name)
PLOT_FIELDS = {"/feedback": ("state",), "/object_pose": ("object",)}


def run_folder(runs_dir: Path, goal_id: str) -> Path:
    """``runs_dir/<goal_id>``, refused (ProtocolError) unless it names a folder directly inside
    ``runs_dir``: a goal id like ``..`` or ``a/../..`` (or a symlink planted there) must never make the
    service write elsewhere. Goal ids are restricted already (``protocol.GOAL_ID_PATTERN``); this
    is the check at the point of use."""
    root = Path(runs_dir).resolve()
    folder = Path(runs_dir) / goal_id
    if not goal_id or folder.resolve().parent != root or folder.name != goal_id:
        raise ProtocolError(f"goal id {goal_id[:64]!r} does not name a folder inside the runs folder",
                            field="goal_id")
    return folder


@dataclass
class RunRecord:
    goal_id: str
    folder: Path
    actual_xy: list[tuple[float, float]] = field(default_factory=list)   # for path.png
    reference_xy: np.ndarray | None = None
    workspace: Workspace | None = None  # the endpoint's, for the run plot
    # what the run plot reads of the messages (topic, log time ns, the fields in PLOT_FIELDS); the
    # messages themselves go to run.mcap as they come
    messages: list[tuple[str, int, dict[str, Any]]] = field(default_factory=list)
    flush_s: float = FLUSH_S   # the longest a logged message waits before it is in the file
    _writer: RecordWriter | None = field(default=None, repr=False)
    _closed: bool = field(default=False, repr=False)

    def log(self, topic: str, data: Any, stamp_s: float | None = None) -> None:
        """Queue one message (a dict, or a contract message, converted in the writer thread) for
        ``run.mcap``; returns at once (the first one starts the writer thread)."""
        if topic not in HANDLERS:
            raise ValueError(f"unknown run record topic {topic!r} (have {', '.join(TOPICS)})")
        writer = self._open()
        if writer is None:
            return
        t_ns = time.time_ns() if stamp_s is None else int(stamp_s * 1e9)
        writer.put(topic, t_ns, data)
        if topic in PLOT_FIELDS:
            get = data.get if isinstance(data, dict) else lambda name: getattr(data, name, None)
            self.messages.append((topic, t_ns, {name: get(name) for name in PLOT_FIELDS[topic]}))

    def metadata(self, name: str, values: dict[str, Any]) -> None:
        """An MCAP metadata record (values that are not strings are written as JSON)."""
        writer = self._open()
        if writer is not None:
            writer.metadata(name, dumps_values(values))

    def begin(self, goal: Goal, ctx: GoalContext, controller: GoalController) -> None:
        """The goal's start: the goal message, the workspace outline and the metadata of the run."""
        self.log("/goal", goal.to_dict())
        workspace = ctx.endpoint.workspace
        if workspace is not None:
            self.log("/workspace", [list(v) for v in workspace.vertices])
        try:
            described = run_metadata(goal, ctx, controller, workspace)
        except Exception:  # noqa: BLE001 - a record without metadata, not a goal without a record
            log.exception("goal %s: the run record's metadata could not be built", self.goal_id)
            return
        for name, values in described.items():
            self.metadata(name, values)

    def release(self) -> None:
        """Drop the paths and close ``run.mcap`` (without a result if :meth:`write` did not run); no wait."""
        if self._writer is not None:
            self._writer.abandon()
        self._writer = None
        self._closed = True
        self.messages = []
        self.actual_xy = []
        self.reference_xy = None

    @property
    def writing(self) -> bool:
        """Whether ``run.mcap`` is open (a writer thread holds it and queued messages)."""
        return self._writer is not None

    def _open(self) -> RecordWriter | None:
        if self._writer is None and not self._closed:
            self._writer = RecordWriter(self.folder / "run.mcap", self.flush_s)
            self._writer.start()
        return self._writer

    # -- the end (blocking: call in a worker thread) ----------------------------------------------
    def write(self, result: dict[str, Any]) -> Path:
        """Close ``run.mcap`` with the result, then write ``result.json`` and ``path.png`` atomically."""
        writer = self._open()
        self._writer, self._closed = None, True
        if writer is not None:
            writer.finish(result, time.time_ns())
        self.folder.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(self.folder / "result.json", json.dumps(result, indent=2).encode())
        if self.reference_xy is not None or self.actual_xy:
            atomic_write_bytes(self.folder / "path.png", run_plot.png_bytes(run_plot.RunPlot.of_record(self, result)))
        return self.folder

