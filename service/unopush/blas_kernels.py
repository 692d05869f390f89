"""One set of BLAS kernels on every machine, so a lockstep run gives the same digits everywhere.

numpy's and scipy's OpenBLAS pick their kernels by CPU at load: Haswell (AVX2) kernels on AMD Zen,
SkylakeX (AVX-512) on recent Intel. The sums come out in another order, the last bits differ, and
the chaotic closed loop turns that into other runs (a circle on A: 0.648 mm in 1789 steps with the
Haswell kernels, 0.708 mm in 1774 with SkylakeX, same code and seed). ``OPENBLAS_CORETYPE`` fixes
the choice; it must be in the environment before OpenBLAS loads (the first ``import numpy``), so
``import unopush`` sets it, and child processes inherit it. A value already set is kept (a user's
choice); a CPU without AVX2, or a process that imported numpy before, is left as it is.
"""

from __future__ import annotations

import os
import sys

ENV = "OPENBLAS_CORETYPE"
KERNELS = "Haswell"  # AVX2 + FMA: every x86-64 CPU of the last decade runs them


def _has_avx2() -> bool:
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("flags"):
                    flags = line.split(":", 1)[1].split()
                    return "avx2" in flags and "fma" in flags
    except OSError:
        pass
    return False


def pin_blas_kernels() -> str | None:
    """Set OPENBLAS_CORETYPE to the project's kernels where that takes effect; the value in force
    (None: OpenBLAS chooses)."""
    if ENV in os.environ or "numpy" in sys.modules:
        return os.environ.get(ENV)
    if _has_avx2():
        os.environ[ENV] = KERNELS
    return os.environ.get(ENV)
