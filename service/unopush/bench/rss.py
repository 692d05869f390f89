"""Resident memory of a process tree from /proc (Linux; no dependency): a process and all its
descendants, summed from each one's ``VmRSS`` (or another field, e.g. ``RssAnon``) in
``/proc/<pid>/status``.

``VmRSS`` also counts the file-backed pages of the libraries a process maps, which the kernel may
drop when they are cold and fault back in when they are used (on this project's machines a DAMON
``pageout`` scheme runs, with no swap: it can reclaim only such pages), so it moves by tens of MB
with no allocation. ``RssAnon`` (heap, stacks, anonymous mappings) is what a leak grows."""

from __future__ import annotations

import os
from pathlib import Path

PROC = Path("/proc")


def _parents() -> dict[int, int]:
    """pid -> parent pid of every process visible now."""
    parents = {}
    for entry in os.scandir(PROC):
        if not entry.name.isdigit():
            continue
        try:
            stat = (PROC / entry.name / "stat").read_text()
        except OSError:
            continue  # it exited meanwhile
        # the command name in parentheses may hold spaces: the fields after the last ')' are fixed
        fields = stat[stat.rindex(")") + 2:].split()
        parents[int(entry.name)] = int(fields[1])
    return parents


def descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for child, parent in _parents().items():
        children.setdefault(parent, []).append(child)
    found, frontier = [], [pid]
    while frontier:
        kids = children.get(frontier.pop(), [])
        found += kids
        frontier += kids
    return found


def vm_rss_kb(pid: int, field: str = "VmRSS") -> int:
    """The process's ``field`` (VmRSS, RssAnon, RssFile) in kB; 0 when it is gone (or a kernel thread
    without one)."""
    try:
        for line in (PROC / str(pid) / "status").read_text().splitlines():
            if line.startswith(f"{field}:"):
                return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return 0


def tree_rss_mb(pid: int, field: str = "VmRSS") -> float:
    """Resident memory (``field``) of ``pid`` and its descendants (MB = 10⁶ bytes)."""
    return sum(vm_rss_kb(p, field) for p in [pid, *descendants(pid)]) * 1024 / 1e6
