"""How many threads the DEM kernels use, and the fixed blocks that make parallel runs deterministic.

The thread count is, in this order of precedence:

1. the last :func:`set_threads` call (a workflow rule script passes its Snakemake
   ``threads``);
2. the environment variable ``GRANULAR_THREADS``;
3. the environment variable ``NUMBA_NUM_THREADS`` when it is set explicitly;
4. otherwise 1.

One thread runs the serial kernels: the default (tests, CI, a plain ``granular run``) is the
serial path, bit for bit the same as before the parallel kernels existed. More threads run
the ``prange`` kernels of :mod:`granular.engine.contact`, :mod:`granular.engine.integrate` and
(the list rebuild, whose result does not depend on the blocks)
:mod:`granular.engine.neighbours`. Those are
deterministic: the work is cut into one block of neighbour-list rows (particles) per
thread, balanced by their pairs and fixed by the thread count and the list (not by the
scheduler). A block writes the forces of its own particles only: a pair whose partner j lies
in a later block is listed with its reaction (a half neighbour list scatters into j), and
those lists are added in block order after the blocks finish; the kinetic energy's partial
sums and the wall forces likewise. So a run with ``t`` threads gives the same bits every
time, and differs from the serial run only by the order of floating-point summation (about
1e-16 relative per step; a long chaotic run then drifts apart, as any change of summation
order makes it do). Settle and compaction datasets record the count (``kernel_threads``).

The count is the number of blocks, so a given setting gives the same bits on any machine
with FMA instructions (the kernels fuse multiply-adds: :data:`granular.engine.contact.FMA`)
and on any number of cores: numba runs at most its pool size of threads
(``numba.config.NUMBA_NUM_THREADS``, the number of cores unless ``NUMBA_NUM_THREADS`` says
otherwise) and at most :func:`set_cores`, and queues any further blocks. A workflow job takes
its blocks from its scene's plan and its cores from Snakemake
(:func:`granular.pipeline.simulation.set_job_threads`), so a large settle can run on one core
beside other jobs and still write the dataset it writes on two.

The blocks and their scratch are a state group, :class:`granular.engine.state.Blocks`, made
for each list by :func:`granular.engine.neighbours.make_blocks` from :func:`row_blocks`.
"""

import logging
import os

import numpy as np
from numba import njit

from .cache import lock_numba_cache

lock_numba_cache()   # saves to numba's cache one process at a time (granular.engine.cache)

log = logging.getLogger("granular")

_requested = None
_cores = None


def _count(n, what):
    """``n`` as an int >= 1, or None; a ``ValueError`` naming ``what`` otherwise."""
    if n is None:
        return None
    n = int(n)
    if n < 1:
        raise ValueError(f"{what} {n} is not allowed: it must be an integer >= 1")
    return n


def set_threads(n):
    """Use ``n`` threads (an int >= 1) in the kernels from now on; ``None`` goes back to the
    environment's choice. Returns the count in effect."""
    global _requested
    _requested = _count(n, "thread count")
    return threads()


def set_cores(n):
    """Run the blocks on at most ``n`` OS threads (an int >= 1; ``None``: numba's pool). The
    result does not change: it is set by the block count (:func:`threads`) alone, and blocks
    beyond the cores queue. Returns the cap in effect."""
    global _cores
    _cores = _count(n, "core count")
    return _cores


def _from_environment():
    for var in ("GRANULAR_THREADS", "NUMBA_NUM_THREADS"):
        value = os.environ.get(var, "").strip()
        if value:
            try:
                n = int(value)
            except ValueError:
                raise ValueError(f"environment variable {var} = {value!r} is not allowed: "
                                 f"it must be an integer >= 1") from None
            if n < 1:
                raise ValueError(f"environment variable {var} = {value!r} is not allowed: "
                                 f"it must be an integer >= 1")
            return n
    return 1


# Threads are started and stopped three times a step (predictor, forces, corrector), a few
# hundred microseconds apart: TBB's workers sleep between the regions and waking them costs
# as much again, OpenMP workers that spin a little first (GOMP_SPINCOUNT) do not, so that is
# the layer asked for when more than one thread is requested and the user has not chosen one
# (NUMBA_THREADING_LAYER; benchmarks/README.md, "Threads").
SPINCOUNT = "30000000"


def _prefer_openmp():
    import numba
    if os.environ.get("NUMBA_THREADING_LAYER") or numba.config.THREADING_LAYER != "default":
        return
    try:
        from numba.np.ufunc import omppool  # noqa: F401
    except ImportError:      # no OpenMP runtime: numba's default choice
        return
    os.environ.setdefault("GOMP_SPINCOUNT", SPINCOUNT)
    numba.config.THREADING_LAYER = "omp"


def threads():
    """The thread count the kernels use now (see the module docstring): the number of blocks
    the parallel kernels cut the work into, which alone sets their result. When it is above 1,
    numba runs that many threads (at most its pool: more blocks than threads just queue),
    on the OpenMP layer unless ``NUMBA_THREADING_LAYER`` chooses (see :data:`SPINCOUNT`)."""
    import numba
    n = _requested if _requested is not None else _from_environment()
    if n > 1:
        _prefer_openmp()     # before numba starts its threads; no effect once they run
        run = min(n, numba.config.NUMBA_NUM_THREADS, _cores or n)
        if run < n:
            log.debug("%d blocks on %d threads (numba's pool %d, cores %s)", n, run,
                      numba.config.NUMBA_NUM_THREADS, _cores)
        if numba.get_num_threads() != run:
            numba.set_num_threads(run)
    return n


@njit(cache=True)
def row_blocks(nl_start, n_walls, n_blocks):
    """Boundaries (n_blocks + 1,) of contiguous row blocks of a neighbour list with about
    the same work each: row i costs its pairs plus ``n_walls`` wall checks plus one."""
    n = nl_start.shape[0] - 1
    out = np.empty(n_blocks + 1, dtype=np.int64)
    total = nl_start[n] + (n_walls + 1) * n
    out[0] = 0
    i = 0
    for b in range(1, n_blocks):
        goal = total * b // n_blocks
        while i < n and nl_start[i] + (n_walls + 1) * i < goal:
            i += 1
        out[b] = i
    out[n_blocks] = n
    return out


@njit(cache=True)
def even_blocks(n, n_blocks):
    """Boundaries (n_blocks + 1,) of ``n_blocks`` contiguous blocks of ``range(n)``."""
    out = np.empty(n_blocks + 1, dtype=np.int64)
    for b in range(n_blocks + 1):
        out[b] = b * n // n_blocks
    return out
