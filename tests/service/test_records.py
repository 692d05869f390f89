"""A run record's folder is always directly inside the runs folder, whatever the goal id says; its
``run.mcap`` has the Foxglove channels and metadata, is on disk while the goal runs (readable after a
kill, recognisably incomplete) and is closed by the result."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from unopush.core.workspace import Workspace
from unopush.errors import ProtocolError
from unopush.protocol import EeState, Goal, GoalFeedback, GoalResult, Keys, ObjectPose
from unopush.service.config import ServiceConfig
from unopush.service.context import GoalContext, Peers
from unopush.service.goal_config import goal_controller
from unopush.service.record_channels import json_schemas
from unopush.service.record_reader import read_record
from unopush.service.records import RunRecord, run_folder
from unopush.transport.session import ZenohConfig


@pytest.mark.parametrize("goal_id", ["..", ".", "", "a/..", "../runs2", "a/b", "/etc"])
def test_ids_that_leave_the_runs_folder_are_refused(tmp_path, goal_id):
    with pytest.raises(ProtocolError) as err:
        run_folder(tmp_path / "runs", goal_id)
    assert err.value.field == "goal_id"


def test_a_symlink_planted_in_the_runs_folder_is_refused(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "g1").symlink_to(tmp_path)
    with pytest.raises(ProtocolError):
        run_folder(runs, "g1")


def test_an_ordinary_id_names_its_folder_as_configured(tmp_path):
    assert run_folder(tmp_path / "runs", "g-1_a") == tmp_path / "runs" / "g-1_a"


def test_release_drops_what_the_record_collected(tmp_path):
    record = RunRecord("g1", tmp_path / "g1")
    record.log("/goal", {"goal_id": "g1"})
    record.actual_xy.append((0.0, 0.0))
    record.write({"status": "succeeded"})
    record.release()
    assert (record.messages, record.writing, record.actual_xy, record.reference_xy) == ([], False, [], None)
    assert (tmp_path / "g1" / "result.json").exists()


# -- run.mcap: Foxglove channels, metadata, incremental writing --------------------------------------

WORKSPACE = Workspace.rectangle((-0.3, 0.3), (-0.3, 0.3))
GOAL = Goal.model_validate({"schema": 1, "goal_id": "g1", "reference": {"kind": "circle", "radius_m": 0.1},
                            "models": {"source": "learn", "pushes": 10}})
FOXGLOVE = {"/object/pose": "foxglove.PoseInFrame", "/pusher/pose": "foxglove.PoseInFrame",
            "/tf": "foxglove.FrameTransforms", "/workspace": "foxglove.SceneUpdate",
            "/reference": "foxglove.SceneUpdate", "/object/path": "foxglove.SceneUpdate",
            "/pusher/command": "foxglove.SceneUpdate"}
JSON = {"/goal": "unopush.Goal", "/object/pose/detail": "unopush.ObjectPose", "/ee/state": "unopush.EeState",
        "/command": "unopush.Command", "/feedback": "unopush.GoalFeedback", "/result": "unopush.GoalResult"}


class FakeEndpoint:
    workspace = WORKSPACE
    info = None


def goal_context(tmp_path) -> GoalContext:
    config = replace(ServiceConfig(), runs_dir=tmp_path / "runs",
                     zenoh=ZenohConfig(user="someone", password="secret-password"))
    return GoalContext(az=None, keys=Keys("uno/t"), config=config, endpoint=FakeEndpoint(), poses=None, store=None,
                       peers=Peers(), make_ticker=lambda: None)


def log_ticks(record: RunRecord, ticks: range) -> None:
    """What the tick loop logs per tick: the pusher's state, the pose, the command and the feedback."""
    for i in ticks:
        x = 0.1 * math.cos(i / 20)
        record.log("/ee_state", EeState(stamp_s=i * 0.05, position=[x - 0.03, 0.0, 0.01], velocity=[0.0, 0.0, 0.0],
                                        status="moving"))
        record.log("/object_pose", ObjectPose(stamp_s=i * 0.05, publish_wall_s=time.time(), x=x, y=0.0, theta=0.1,
                                              source="truth"))
        record.log("/command", {"tick": i, "path": [[x - 0.03, 0.0], [x - 0.02, 0.0]], "speed_mps": 0.05,
                                "phase": "push"})
        record.log("/feedback", GoalFeedback(goal_id="g1", state="tracking", tick=i, pushes=0, progress=i / 100,
                                             error_mm=1.0, mae_mm=1.0, pose=[x, 0.0, 0.1], compute_ms=3.0))


def started_record(tmp_path, flush_s: float = 1.0) -> RunRecord:
    record = RunRecord("g1", tmp_path / "runs" / "g1", flush_s=flush_s)
    ctx = goal_context(tmp_path)
    record.begin(GOAL, ctx, goal_controller(GOAL, ctx.config, WORKSPACE))
    record.log("/reference", {"points": [[0.1 * math.cos(a), 0.1 * math.sin(a), 0.0] for a in np.linspace(0, 6, 50)]})
    return record


def test_a_written_record_has_foxglove_and_json_channels_metadata_and_every_message(tmp_path):
    record = started_record(tmp_path)
    log_ticks(record, range(40))
    record.metadata("model", {"source": "learn", "name": "", "metadata": {"pushes": 10}})
    record.write(GoalResult(goal_id="g1", status="succeeded", mae_mm=1.0, steps=40).to_dict())
    contents = read_record(tmp_path / "runs" / "g1" / "run.mcap")
    assert contents.complete
    assert {t: c[0] for t, c in contents.channels.items()} == {**FOXGLOVE, **JSON}
    assert all(contents.channels[t][1:] == ("protobuf", "protobuf") for t in FOXGLOVE)
    assert all(contents.channels[t][1:] == ("jsonschema", "json") for t in JSON)
    assert contents.counts["/object/pose"] == contents.counts["/pusher/pose"] == contents.counts["/feedback"] == 40
    assert contents.counts["/tf"] == 80  # one per pose (object and pusher), one per pusher state
    assert (contents.counts["/goal"], contents.counts["/workspace"], contents.counts["/reference"],
            contents.counts["/result"]) == (1, 1, 1, 1)
    assert contents.counts["/object/path"] >= 1
    # what the run plot reads, kept until the record is released: a few fields per message, not the messages
    assert [m[2] for m in record.messages] == [{"object": ""}, {"state": "tracking"}] * 40
    assert contents.json_messages["/result"][0]["status"] == "succeeded"
    assert set(contents.metadata) == {"goal", "versions", "service", "controller", "endpoint", "model", "result"}
    assert contents.metadata["result"] == {"status": "succeeded", "complete": "true"}
    assert json.loads(contents.metadata["endpoint"]["workspace"]) == WORKSPACE.to_dict()
    assert "foxglove-sdk" in contents.metadata["versions"]
    assert "secret-password" not in json.dumps(contents.metadata)  # the Zenoh section (credentials) is left out


def test_json_channels_carry_the_contracts_json_schemas(tmp_path):
    schemas = json_schemas()
    assert schemas["/feedback"]["title"] == "unopush.GoalFeedback"
    assert {"error_mm", "mae_mm", "pose", "schema"} <= set(schemas["/feedback"]["properties"])
    assert all(s["type"] == "object" and s.get("properties") for s in schemas.values())


def test_a_record_is_on_disk_while_the_goal_runs_and_recognisably_incomplete(tmp_path):
    record = started_record(tmp_path, flush_s=0.05)
    log_ticks(record, range(30))
    path = tmp_path / "runs" / "g1" / "run.mcap"
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and (not path.exists() or read_record(path).counts["/feedback"] < 30):
        time.sleep(0.05)
    contents = read_record(path)  # the writer is still open: no summary, no result
    assert contents.counts["/feedback"] == contents.counts["/object/pose"] == 30
    assert not contents.finished and not contents.complete
    assert record.writing
    record.release()  # a goal ended without a result: the file is closed, still without one
    record_thread_ends(tmp_path)
    contents = read_record(path)
    assert contents.finished and not contents.complete and contents.counts["/feedback"] == 30


def record_thread_ends(tmp_path, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while any(t.name == "record-g1" for t in threading.enumerate()):
        assert time.monotonic() < deadline, "the record's writer thread did not end"
        time.sleep(0.02)


KILLED_WRITER = """
import os, signal, sys, time
sys.path.insert(0, {root!r})
from pathlib import Path
from tests.service.test_records import started_record, log_ticks
record = started_record(Path({tmp!r}))
log_ticks(record, range(50))
time.sleep(1.5)            # one flush (at most 1 s) has put the 50 ticks on disk
log_ticks(record, range(50, 60))
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_a_killed_service_leaves_a_readable_record_up_to_its_last_second(tmp_path):
    root = str(Path(__file__).resolve().parents[2])
    proc = subprocess.run([sys.executable, "-c", KILLED_WRITER.format(root=root, tmp=str(tmp_path))],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    contents = read_record(tmp_path / "runs" / "g1" / "run.mcap")
    assert contents.counts["/feedback"] >= 50 and contents.counts["/object/pose"] >= 50
    assert contents.counts["/goal"] == 1 and "goal" in contents.metadata
    assert not contents.finished and not contents.complete


def test_an_unwritable_record_fails_the_write_and_keeps_nothing(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "g1").write_text("a file where the folder should be")
    record = RunRecord("g1", tmp_path / "runs" / "g1")
    log_ticks(record, range(5))
    with pytest.raises(OSError):
        record.write({"status": "succeeded"})
    assert not record.writing
    record_thread_ends(tmp_path)


def test_unknown_topics_are_refused(tmp_path):
    with pytest.raises(ValueError, match="/timing"):
        RunRecord("g1", tmp_path / "g1").log("/timing", {})


def test_written_records_leave_no_channels_behind_in_the_sdk(tmp_path):
    import foxglove.channel

    before = len(foxglove.channel._channels_by_id)  # the SDK's registry of JSON channels, never emptied by itself
    for goal_id in ("g1", "g2", "g3"):
        record = RunRecord(goal_id, tmp_path / goal_id)
        log_ticks(record, range(3))
        record.write({"status": "succeeded"})
    assert len(foxglove.channel._channels_by_id) == before
