"""Process-wide settings that keep the wall-clock loop on time and the service's memory flat.

Applied once by ``unopush serve`` (:func:`tune_before_start` before any thread exists,
:func:`freeze_startup_heap` once everything is imported and declared). Measured by ``unopush bench
soak`` (docs/reliability.md, "Soak").
"""

from __future__ import annotations

import ctypes
import functools
import gc
import logging
import sys

log = logging.getLogger(__name__)

M_ARENA_MAX = -8  # glibc's mallopt parameter (malloc.h)


def tune_before_start(gil_switch_interval_s: float, malloc_arena_max: int) -> None:
    """The GIL hand-over interval: a thread that holds the GIL (the record writer, Zenoh callbacks)
    makes the event loop wait up to this long when a tick wakes (Python's default 5 ms). The malloc
    arenas: glibc gives each new thread its own (up to 8 per core), and the goals' threads left the
    service's resident memory growing over its first goals; 0 keeps glibc's default."""
    sys.setswitchinterval(gil_switch_interval_s)
    if malloc_arena_max > 0:
        _mallopt(M_ARENA_MAX, malloc_arena_max)


def freeze_startup_heap() -> None:
    """Move every object alive now (imported modules, the declared service) out of the collector's
    reach: a full collection then walks only what goals create, not the libraries' hundreds of
    thousands of objects, so it no longer stalls a tick."""
    gc.collect()
    gc.freeze()


def return_free_heap() -> None:
    """Give the heap's free pages back to the system after a goal (glibc ``malloc_trim``; elsewhere
    nothing): what a goal allocated and freed would otherwise stay resident, a few MB up and down
    from goal to goal. Called in a worker thread (ctypes releases the GIL for the call)."""
    libc = _libc()
    if libc is not None and hasattr(libc, "malloc_trim"):
        libc.malloc_trim(0)


@functools.cache
def _libc() -> ctypes.CDLL | None:
    """The C library's symbols through the process's own global namespace (dlopen(NULL)): no
    ``ctypes.util.find_library``, which runs ``ldconfig`` in a subprocess, a fork of the whole service."""
    try:
        return ctypes.CDLL(None)
    except OSError:
        return None


def _mallopt(param: int, value: int) -> None:
    libc = _libc()
    ok = libc is not None and hasattr(libc, "mallopt") and libc.mallopt(param, value) == 1
    if not ok:  # not glibc (musl, macOS): the default allocator stays
        log.info("mallopt(%d, %d) not available here; the allocator keeps its defaults", param, value)
