"""Throughput of the DEM step on the paper scene (N = 1980) from a settled state.

    python benchmarks/throughput.py [--steps 5000] [--settled-dir results]

For mu = 0 and 0.3 and each integrator, runs a fixed number of steps at dt = 1e-4 s on one
thread and prints one JSON line per case (saved under benchmarks/results/, ``record.py``):
``{"case", "N", "steps", "dt", "seconds", "particle_steps_per_s"}``. The settled states are
taken from ``results/paper_mu{mu}/settled.nc`` when the workflow has made them, else settled
here first (about a minute each). Compilation is excluded (a warm-up run precedes timing).
"""

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from granular.engine.engine import Engine  # noqa: E402
from granular.engine.walls import WallSet  # noqa: E402
from granular.model.scene import Scene  # noqa: E402

from paper_state import settled_state  # noqa: E402
from record import Record  # noqa: E402

DT = 1e-4


def run_case(state, mu, scheme, steps):
    """One timed case on ``state``: the JSON-able result line."""
    scene = Scene.from_mapping({"contact": {"friction": mu},
                                "integrator": {"scheme": scheme, "dt": DT}})
    eng = Engine(scene, state, WallSet.of_state(state))
    eng.run(50 * DT, 1.0)          # compile / warm caches
    t0 = time.perf_counter()
    eng.run(steps * DT, 1.0)
    seconds = time.perf_counter() - t0
    return {"case": f"{scheme}-mu{mu:g}", "N": eng.n, "steps": steps, "dt": DT,
            "seconds": round(seconds, 4), "particle_steps_per_s": round(eng.n * steps / seconds)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--settled-dir", default="results")
    args = ap.parse_args()
    with Record("throughput") as rec:
        for mu in (0.0, 0.3):
            state = settled_state(mu, args.settled_dir)
            for scheme in ("gear5", "verlet"):
                rec.line(run_case(state, mu, scheme, args.steps))


if __name__ == "__main__":
    main()
