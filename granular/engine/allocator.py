"""How the C heap hands the engine's large arrays back to the system when they are freed.

Units: bytes. Every list rebuild frees the old neighbour list and tangential history and
allocates the new ones, a few percent larger or smaller. glibc's ``malloc`` serves a block
above its mmap threshold with its own mapping, returned to the system on ``free``, but it
raises that threshold to the size of each such block freed (up to 32 MiB), so after the
first rebuilds the lists come from the heap, whose freed space mostly stays resident: the
resident set then grows well past what the engine holds at its largest moment
(benchmarks/README.md, "Allocator"). A fixed threshold of :data:`MMAP_THRESHOLD` keeps every
array above it in its own mapping, so the resident set follows what the engine holds. The
cost is the first touch of the fresh pages of each new list (about a page fault per 4 KiB).
The engine sets it at set-up (:class:`granular.engine.engine.Engine`).
"""

import ctypes
import ctypes.util
import logging
import os

log = logging.getLogger("granular")

MMAP_THRESHOLD = 256 * 1024
"""Bytes from which a block gets its own mapping (the neighbour list and history of some
10 000 particles and more; smaller ones stay on the heap, where reuse is cheaper)."""

_M_MMAP_THRESHOLD = -3          # glibc's mallopt parameter number (malloc.h)
_done = False


def keep_large_arrays_mapped():
    """Fix glibc's mmap threshold at :data:`MMAP_THRESHOLD` (once per process). Returns True
    when set; False where the C library is not glibc, or the user chose a threshold
    (``MALLOC_MMAP_THRESHOLD_`` in the environment: left as it is)."""
    global _done
    if _done:
        return True
    if os.environ.get("MALLOC_MMAP_THRESHOLD_"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    _done = bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD))
    if not _done:
        log.debug("mallopt(M_MMAP_THRESHOLD, %d) refused", MMAP_THRESHOLD)
    return _done
