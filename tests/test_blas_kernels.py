"""`import unopush` pins OpenBLAS's kernels before numpy loads them (unopush/blas_kernels.py), and a
value already in the environment is kept."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from unopush.blas_kernels import ENV, KERNELS, _has_avx2

PROBE = """
import json, os, unopush, numpy, threadpoolctl
info = [i for i in threadpoolctl.threadpool_info() if i.get("internal_api") == "openblas"]
print(json.dumps({"env": os.environ.get("OPENBLAS_CORETYPE"), "arch": [i.get("architecture") for i in info]}))
"""


def _probe(env: dict[str, str]) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not _has_avx2(), reason="the pinned kernels need AVX2")
def test_import_unopush_pins_the_openblas_kernels():
    env = {k: v for k, v in os.environ.items() if k != ENV}
    seen = _probe(env)
    assert seen["env"] == KERNELS and seen["arch"] and set(seen["arch"]) == {KERNELS}, seen


def test_a_kernel_choice_in_the_environment_is_kept():
    seen = _probe({**os.environ, ENV: "Sandybridge"})
    assert seen["env"] == "Sandybridge" and set(seen["arch"]) <= {"Sandybridge"}, seen
