"""Tests for granular.engine.allocator: freed large arrays leave the resident set."""

import os
import subprocess
import sys
import textwrap

import pytest

# In a fresh interpreter: the heap of the test process holds free space left by earlier
# tests, which malloc reuses before it maps anything, whatever the threshold.
_PROBE = textwrap.dedent("""
    import numpy as np
    from granular.engine import allocator

    def rss():
        with open("/proc/self/status") as fh:
            return next(int(l.split()[1]) * 1024 for l in fh if l.startswith("VmRSS:"))

    mapped = allocator.keep_large_arrays_mapped()
    big = np.ones(2_000_000)          # 16 MiB: freeing it raises glibc's dynamic threshold
    del big
    block = np.ones(1_000_000)        # 8 MiB, touched
    # a small block behind it: the first ones may fill holes left earlier in the heap
    behind = [np.ones(1000)]
    while behind[-1].ctypes.data < block.ctypes.data and len(behind) < 1000:
        behind.append(np.ones(1000))
    held = rss()
    del block
    print(mapped, held - rss(), behind[-1].sum(), allocator.keep_large_arrays_mapped())
""")


def _probe(env=None):
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         check=True, env=env).stdout.split()
    return out[0] == "True", int(out[1]), float(out[2]), out[3] == "True"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc and /proc: Linux only")
def test_a_freed_large_array_is_returned_to_the_system():
    """With the threshold fixed, a large block freed in the middle of the heap is unmapped:
    glibc's own rule would have raised its threshold past 8 MiB after the 16 MiB block was
    freed and served the 8 MiB one from the heap, where it stays resident behind the small
    block allocated after it."""
    mapped, released, small, still = _probe()
    if not mapped:
        pytest.skip("not glibc, or MALLOC_MMAP_THRESHOLD_ set by the user")
    assert released > 7 * 2 ** 20
    assert small == 1000.0
    assert still                                     # once per process, still in effect


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc and /proc: Linux only")
def test_a_users_threshold_is_left_alone_and_the_heap_keeps_the_block():
    """The control: with the user's threshold of 32 MiB the 8 MiB block comes from the heap
    and stays resident after it is freed, and the library does not override it."""
    env = dict(os.environ, MALLOC_MMAP_THRESHOLD_=str(32 * 2 ** 20))
    mapped, released, _, _ = _probe(env)
    assert not mapped
    assert released < 2 ** 20
