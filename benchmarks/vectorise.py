"""Whether LLVM vectorises a contact-law loop under numba: over contiguous buffers, and over
partners read through an index (a gather), the form a force pass over a contact list takes.

    python benchmarks/vectorise.py [--contacts 6500] [--repeats 2000]

Each loop is compiled in a fresh process with LLVM's loop-vectorizer remarks on
(``-pass-remarks-missed``, ``-pass-remarks-analysis``, ``-pass-remarks``: printed by LLVM on
the process's standard error) and timed on random data. The law is the distance, overlap
and normal of a pair, the part every contact runs. Prints one JSON line per loop:
``{"loop", "vectorised", "remarks", "packed_sqrt", "ns_per_contact"}``, saved under
benchmarks/results/ (``record.py``). The loops:

- ``buffers``: the pairs' separations already in contiguous arrays, the results into others;
- ``gather``: the positions and radii read as ``pos[ci[c]]``, ``pos[cj[c]]``, the results into
  arrays passed in;
- ``gather_own_buffers``: the same, the results into arrays the function allocates.
"""

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from record import Record  # noqa: E402

CHILD = r"""
import json, sys, time
import llvmlite.binding as llvm
for kind in ("missed", "analysis", ""):
    llvm.set_option("", "-pass-remarks" + ("-" + kind if kind else "") + "=loop-vectorize")
import numpy as np
from numba import njit

FMA = {"contract"}


@njit(fastmath=FMA, error_model="numpy")
def buffers(dx, dy, dz, rsum, o0, o1, o2):
    for c in range(dx.shape[0]):
        d = np.sqrt(dx[c] * dx[c] + dy[c] * dy[c] + dz[c] * dz[c])
        h = rsum[c] - d
        o0[c] = h * dx[c] / d
        o1[c] = h * dy[c] / d
        o2[c] = h * dz[c] / d


@njit(fastmath=FMA, error_model="numpy")
def gather(ci, cj, pos, radius, o0, o1, o2):
    for c in range(ci.shape[0]):
        i, j = ci[c], cj[c]
        dx, dy, dz = pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1], pos[i, 2] - pos[j, 2]
        d = np.sqrt(dx * dx + dy * dy + dz * dz)
        h = radius[i] + radius[j] - d
        o0[c] = h * dx / d
        o1[c] = h * dy / d
        o2[c] = h * dz / d


@njit(fastmath=FMA, error_model="numpy")
def gather_own_buffers(ci, cj, pos, radius):
    m = ci.shape[0]
    o0, o1, o2 = np.empty(m), np.empty(m), np.empty(m)
    gather(ci, cj, pos, radius, o0, o1, o2)
    return o0, o1, o2


name, m, repeats = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
rng = np.random.default_rng(0)
n = m // 3
pos, radius = rng.random((n, 3)), 0.1 * rng.random(n)
ci, cj = rng.integers(0, n, m), rng.integers(0, n, m)
out = (np.empty(m), np.empty(m), np.empty(m))
sep = pos[ci] - pos[cj]
args = {"buffers": (sep[:, 0].copy(), sep[:, 1].copy(), sep[:, 2].copy(),
                    radius[ci] + radius[cj]) + out,
        "gather": (ci, cj, pos, radius) + out,
        "gather_own_buffers": (ci, cj, pos, radius)}[name]
f = {"buffers": buffers, "gather": gather, "gather_own_buffers": gather_own_buffers}[name]
f(*args)
asm = "".join(f.inspect_asm().values())
t = time.perf_counter()
for _ in range(repeats):
    f(*args)
s = time.perf_counter() - t
print(json.dumps({"packed_sqrt": "vsqrtpd" in asm,
                  "ns_per_contact": round(s / repeats / m * 1e9, 2)}))
"""

LOOPS = ("buffers", "gather", "gather_own_buffers")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--contacts", type=int, default=6500)
    ap.add_argument("--repeats", type=int, default=2000)
    args = ap.parse_args()
    with Record("vectorise") as rec:
        for name in LOOPS:
            res = subprocess.run([sys.executable, "-c", CHILD, name, str(args.contacts),
                                  str(args.repeats)], capture_output=True, text=True)
            if res.returncode != 0:
                raise RuntimeError(f"{name}: {res.stderr.strip()[-2000:]}")
            remarks = sorted({line.split("remark: <unknown>:0:0: ")[-1].strip()
                              for line in res.stderr.splitlines() if "remark" in line})
            out = json.loads(res.stdout.strip().splitlines()[-1])
            rec.line(dict(loop=name, vectorised=any(r.startswith("vectorized loop")
                                                    for r in remarks),
                          remarks=remarks, **out))


if __name__ == "__main__":
    main()
