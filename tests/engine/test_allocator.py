"""Tests for granular.engine.allocator: freed large arrays leave the resident set."""

import sys

import numpy as np
import pytest

from granular.engine import allocator


def _rss():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise KeyError("VmRSS")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc and /proc: Linux only")
def test_a_freed_large_array_is_returned_to_the_system():
    """With the threshold fixed, a large block freed in the middle of the heap is unmapped:
    glibc's own rule would have raised its threshold past 8 MiB after the 16 MiB block was
    freed and served the 8 MiB one from the heap, where it stays resident behind the small
    block allocated after it."""
    if not allocator.keep_large_arrays_mapped():
        pytest.skip("not glibc, or MALLOC_MMAP_THRESHOLD_ set by the user")
    big = np.ones(2_000_000)          # 16 MiB: freeing it raises a dynamic threshold
    del big
    block = np.ones(1_000_000)        # 8 MiB, touched
    after = np.ones(1000)             # a small block behind it
    held = _rss()
    del block
    freed = _rss()
    assert held - freed > 7 * 2 ** 20
    assert after.sum() == 1000.0
    assert allocator.keep_large_arrays_mapped()      # once per process, still in effect
