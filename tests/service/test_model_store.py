"""The model store survives kills during saves: a model is the old or the new one, never half, and the
temp files a killed save leaves are removed when the service starts (only those, only when stale)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from unopush.protocol import ModelSummary
from unopush.service.model_store import STALE_TEMP_S, ModelStore, checksum

OLD = time.time() - STALE_TEMP_S - 10


def model(i: int) -> dict:
    return {"format": "test", "weights": [float(i)] * 20_000}


def test_stale_temp_files_are_removed_and_nothing_else(tmp_path):
    store = ModelStore(tmp_path)
    store.save("m1", model(1), ModelSummary(name="m1"))
    stale = tmp_path / ".m1.json.abc123.tmp"
    fresh = tmp_path / ".m2.json.def456.tmp"
    other = tmp_path / "notes.tmp"  # not a temp name of ours
    for path in (stale, fresh, other):
        path.write_text("half a model")
    os.utime(stale, (OLD, OLD))
    os.utime(other, (OLD, OLD))
    assert store.remove_stale_temp_files() == [stale]
    assert not stale.exists() and fresh.exists() and other.exists()
    assert store.load("m1")[1] == model(1)
    assert [s.name for s in store.list()] == ["m1"]


SAVER = textwrap.dedent("""
    import sys
    from unopush.protocol import ModelSummary
    from unopush.service.model_store import ModelStore
    store = ModelStore(sys.argv[1])
    print("saving", flush=True)
    i = 0
    while True:
        i += 1
        store.save("m", {"format": "test", "weights": [float(i)] * 200_000}, ModelSummary(name="m"))
""")


def test_killing_a_saving_process_never_corrupts_the_model(tmp_path):
    store = ModelStore(tmp_path)
    store.save("m", model(0), ModelSummary(name="m"))
    for delay_s in (0.05, 0.13, 0.21, 0.34):
        proc = subprocess.Popen([sys.executable, "-c", SAVER, str(tmp_path)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "saving"
        time.sleep(delay_s)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        summary, data = store.load("m")  # raises on a half-written or checksum-failing file
        assert summary.checksum == checksum(data)
        assert len(set(data["weights"])) == 1
    for tmp in tmp_path.glob(".*.tmp"):
        os.utime(tmp, (OLD, OLD))  # as if the service started a while after the kills
    store.remove_stale_temp_files()
    assert sorted(p.name for p in Path(tmp_path).iterdir()) == ["m.json"]
