"""Resident memory from /proc: the whole VmRSS, and the anonymous part a leak grows."""

from __future__ import annotations

import os

from unopush.bench.rss import tree_rss_mb, vm_rss_kb


def test_anonymous_memory_grows_with_an_allocation_and_is_part_of_the_resident_set():
    pid = os.getpid()
    before = tree_rss_mb(pid, "RssAnon")
    block = bytearray(50_000_000)  # 50 MB, touched (zero-filled)
    after = tree_rss_mb(pid, "RssAnon")
    assert after - before > 45, (before, after)
    assert after <= tree_rss_mb(pid) and len(block) == 50_000_000


def test_a_process_that_is_gone_has_no_memory():
    assert vm_rss_kb(2**22 + 12345) == 0 and vm_rss_kb(2**22 + 12345, "RssAnon") == 0
