"""How well this machine's cores run two threads at once, apart from any DEM code.

    python benchmarks/cores.py [--repeats 5] [--threads 2]

Runs three tiny numba loops, one per thread, first on one thread (the blocks one after the
other) and then on ``--threads`` (at once; on the threading layer of the DEM kernels,
:mod:`granular.engine.parallel`), ``--repeats`` times in turn, and prints one JSON
line per loop: ``{"loop", "threads", "seconds_1", "seconds_n", "speedups"}`` (one speed-up per
repetition, one thread's time over n threads'). The loops:

- ``latency``: one chain of dependent multiply-adds (waits on each result: leaves the core's
  units idle most of the time);
- ``integer``: six independent integer chains (keeps the arithmetic units busy);
- ``l1_loads``: sums over a 16 KB array per thread (keeps the load units busy, from L1).

On separate physical cores all three give about n. Virtual CPUs that share physical cores
(with each other or with other tenants' work) give about n for ``latency`` but less, and a
different figure from one repetition to the next, for the other two: what a speed-up of the
DEM kernels on that machine can be judged against (``benchmarks/scaling.py``).
"""

import argparse
import time

import numpy as np
from numba import get_num_threads, njit, prange, set_num_threads

from granular.engine import parallel

from record import Record


@njit(parallel=True)
def latency(n_blocks, m):
    out = np.empty(n_blocks)
    for b in prange(n_blocks):
        x = 0.0
        for _ in range(m):
            x = x * 0.999999 + 1.0
        out[b] = x
    return out.sum()


@njit(parallel=True)
def integer(n_blocks, m):
    out = np.empty(n_blocks, dtype=np.int64)
    for b in prange(n_blocks):
        a0, a1, a2, a3, a4, a5 = 1, 2, 3, 4, 5, 6
        for k in range(m):
            a0 = (a0 ^ k) + 3
            a1 = (a1 ^ k) + 5
            a2 = (a2 ^ k) + 7
            a3 = (a3 ^ k) + 9
            a4 = (a4 ^ k) + 11
            a5 = (a5 ^ k) + 13
        out[b] = a0 + a1 + a2 + a3 + a4 + a5
    return out.sum()


@njit(parallel=True)
def l1_loads(a, m):
    out = np.empty(a.shape[0])
    for b in prange(a.shape[0]):
        s0 = s1 = s2 = s3 = 0.0
        for _ in range(m):
            for k in range(0, a.shape[1], 4):
                s0 += a[b, k]
                s1 += a[b, k + 1]
                s2 += a[b, k + 2]
                s3 += a[b, k + 3]
        out[b] = s0 + s1 + s2 + s3
    return out.sum()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    n = args.threads
    if n < 2:
        ap.error(f"--threads {n} is not allowed: it must be an integer >= 2")
    parallel.set_threads(n)     # the threading layer the DEM kernels run on
    if n > get_num_threads():
        ap.error(f"--threads {n} is not allowed: numba's pool has {get_num_threads()} "
                 f"threads (NUMBA_NUM_THREADS)")
    a = np.random.default_rng(0).random((n, 2048))          # 16 KB a thread
    loops = {"latency": lambda: latency(n, 100_000_000),
             "integer": lambda: integer(n, 200_000_000),
             "l1_loads": lambda: l1_loads(a, 100_000)}
    latency(n, 10), integer(n, 10), l1_loads(a, 1)   # compile first
    times = {(name, t): [] for name in loops for t in (1, n)}
    for _ in range(args.repeats):
        for t in (1, n):
            set_num_threads(t)
            for name, run in loops.items():
                t0 = time.perf_counter()
                run()
                times[(name, t)].append(time.perf_counter() - t0)
    with Record("cores") as rec:
        for name in loops:
            one, many = times[(name, 1)], times[(name, n)]
            rec.line({"loop": name, "threads": n, "seconds_1": [round(x, 4) for x in one],
                      "seconds_n": [round(x, 4) for x in many],
                      "speedups": [round(x / y, 3) for x, y in zip(one, many)]})


if __name__ == "__main__":
    main()
