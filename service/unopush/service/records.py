"""Run records: every goal leaves ``runs/<goal id>/`` with ``run.mcap`` (which Foxglove opens),
``result.json`` and ``path.png`` (reference vs. actual path).

Messages are collected in memory during the run (a goal is a few thousand small messages) and
written once at the end, in a worker thread, each file atomically; then the goal releases them (a
finished goal keeps only its result). The folder of a goal is always a direct child of the runs
folder (:func:`run_folder`).
"""

from __future__ import annotations

import io
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from unopush.core.workspace import Workspace
from unopush.errors import ProtocolError
from unopush.service import run_plot
from unopush.service.model_store import atomic_write_bytes

TOPICS = ("/reference", "/object_pose", "/command", "/feedback", "/result", "/goal")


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
    messages: list[tuple[str, int, dict[str, Any]]] = field(default_factory=list)
    actual_xy: list[tuple[float, float]] = field(default_factory=list)
    reference_xy: np.ndarray | None = None
    workspace: Workspace | None = None  # the endpoint's, for the run plot

    def log(self, topic: str, data: dict[str, Any], stamp_s: float | None = None) -> None:
        t_ns = int((time.time() if stamp_s is None else stamp_s) * 1e9)
        self.messages.append((topic, t_ns, data))

    def release(self) -> None:
        """Drop the collected messages and paths (after the record is written, or when it never will be)."""
        self.messages = []
        self.actual_xy = []
        self.reference_xy = None

    # -- writing (blocking: call in a worker thread) ----------------------------------------------
    def write(self, result: dict[str, Any]) -> Path:
        self.folder.mkdir(parents=True, exist_ok=True)
        self.log("/result", result)
        atomic_write_bytes(self.folder / "run.mcap", self._mcap_bytes())
        atomic_write_bytes(self.folder / "result.json", json.dumps(result, indent=2).encode())
        if self.reference_xy is not None or self.actual_xy:
            atomic_write_bytes(self.folder / "path.png", run_plot.png_bytes(run_plot.RunPlot.of_record(self, result)))
        return self.folder

    def _mcap_bytes(self) -> bytes:
        from mcap.writer import Writer

        buf = io.BytesIO()
        writer = Writer(buf)
        writer.start(profile="", library="unopush")
        schema = writer.register_schema(name="unopush.json", encoding="jsonschema",
                                        data=json.dumps({"type": "object"}).encode())
        channels = {t: writer.register_channel(topic=t, message_encoding="json", schema_id=schema)
                    for t in TOPICS}
        for seq, (topic, t_ns, data) in enumerate(sorted(self.messages, key=lambda m: m[1])):
            writer.add_message(channel_id=channels[topic], log_time=t_ns, publish_time=t_ns,
                               data=json.dumps(data).encode(), sequence=seq)
        writer.finish()
        return buf.getvalue()
