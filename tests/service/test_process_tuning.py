"""`unopush serve`'s process settings: GIL hand-over, malloc arenas, the frozen startup heap.

Each case runs in a fresh interpreter: the settings are process-wide."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from unopush.errors import ConfigError
from unopush.service.config import load_config


def _in_fresh_python(code: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_settings_reach_the_interpreter():
    out = _in_fresh_python(
        "import gc, json, sys\n"
        "from unopush.service.process_tuning import freeze_startup_heap, tune_before_start\n"
        "tune_before_start(0.001, 2)\n"
        "freeze_startup_heap()\n"
        "print(json.dumps({'switch': sys.getswitchinterval(), 'frozen': gc.get_freeze_count()}))\n")
    assert out["switch"] == pytest.approx(0.001)
    assert out["frozen"] > 1000  # the imported modules' objects are out of the collector's walks


@pytest.mark.parametrize("loop", [{"gil_switch_interval_s": 0}, {"gil_switch_interval_s": 1.0},
                                  {"malloc_arena_max": -1}])
def test_out_of_range_settings_are_refused(loop):
    with pytest.raises(ConfigError):
        load_config(None, {"loop": loop})


def test_returning_the_free_heap_gives_freed_pages_back():
    out = _in_fresh_python(
        "import json\n"
        "from unopush.service.process_tuning import return_free_heap\n"
        "def rss():\n"
        "    return int(open('/proc/self/statm').read().split()[1]) * 4096 / 1e6\n"
        "blocks = [bytearray(1000) for _ in range(200_000)]  # 200 MB in small blocks: the heap, not mmap\n"
        "keep = blocks[::1000]\n"
        "del blocks\n"
        "before = rss()\n"
        "return_free_heap()\n"
        "print(json.dumps({'before': before, 'after': rss()}))\n")
    assert out["after"] < out["before"] - 50, out  # most of the freed 200 MB left the resident set
