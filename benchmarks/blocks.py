"""Kernel blocks on fewer cores: what a workflow job pays when its blocks queue on one core.

    python benchmarks/blocks.py [--friction 0 0.3] [--copies 2] [--steps 300] [--rounds 5]

A job's kernels cut the work into the blocks of its scene's plan and run them on the cores
Snakemake gives (``granular.engine.parallel.set_cores``); blocks beyond the cores queue, with
the same bits. On the tiled settled state of ``scaling.py`` (``copies x copies`` copies of the
paper scene, 7920 particles for 2), Gear-5 at dt = 1e-4 s, each friction in this process runs
three engines from the same state, in turn and in reverse order every other round: the serial
kernels, two blocks on two threads, and two blocks on one core. Prints (and saves,
``record.py``) one line per friction and case, ``{"case", "N", "blocks", "cores", "steps",
"particle_steps_per_s", "median_particle_steps_per_s", "over_serial"}`` (best segment, median
segment, best against the serial best), and ``{"case", "same_bits"}``: whether two blocks on
one core ended with the positions, velocities and spins of two blocks on two threads, bit
for bit.
"""

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from paper_state import settled_state  # noqa: E402
from record import Record  # noqa: E402

CASES = {"serial": (1, None), "2 blocks, 2 threads": (2, None), "2 blocks, 1 core": (2, 1)}


def run(mu, copies, steps, rounds, settled_dir):
    """The lines of one friction."""
    import scaling

    from granular.engine import parallel
    from granular.engine.engine import Engine
    from granular.engine.walls import WallSet
    parallel.set_threads(2)                        # the pool first (see scaling.py)
    for blocks in (1, 2):
        parallel.set_threads(blocks)
        scaling._warm_kernels(mu)
    state = scaling.tile(settled_state(mu, settled_dir), copies, copies)
    scene = scaling._scene(mu)
    engines = {}
    for name, (blocks, cores) in CASES.items():
        parallel.set_cores(cores)
        parallel.set_threads(blocks)
        engines[name] = Engine(scene, state, WallSet.of_state(state))
        engines[name].run(20 * scaling.DT, 1.0)
    times = {name: [] for name in CASES}
    for r in range(rounds):
        order = list(CASES.items())
        for name, (blocks, cores) in (order if r % 2 == 0 else order[::-1]):
            parallel.set_cores(cores)
            parallel.set_threads(blocks)
            t0 = time.perf_counter()
            engines[name].run(steps * scaling.DT, 10.0)
            times[name].append(time.perf_counter() - t0)
    parallel.set_cores(None)
    parallel.set_threads(None)
    n = len(state["radius"])
    best = {name: n * steps / min(t) for name, t in times.items()}
    lines = [{"case": f"gear5-mu{mu:g} {name}", "N": n, "blocks": CASES[name][0],
              "cores": CASES[name][1] or CASES[name][0], "steps": steps,
              "particle_steps_per_s": round(best[name]),
              "median_particle_steps_per_s": round(n * steps / float(np.median(times[name]))),
              "over_serial": round(best[name] / best["serial"], 3)} for name in CASES]
    a, b = (engines[k].particles for k in ("2 blocks, 2 threads", "2 blocks, 1 core"))
    lines.append({"case": f"gear5-mu{mu:g}", "same_bits": all(
        np.array_equal(getattr(a, f), getattr(b, f)) for f in ("pos", "vel", "omega"))})
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--friction", type=float, nargs="+", default=[0.0, 0.3])
    ap.add_argument("--copies", type=int, default=2)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--settled-dir", default=os.path.join(HERE, "..", "results"),
                    help="where paper_mu{mu}/settled.nc may be (else it is settled here)")
    args = ap.parse_args()
    with Record("blocks") as rec:
        for mu in args.friction:
            for line in run(mu, args.copies, args.steps, args.rounds, args.settled_dir):
                rec.line(line)


if __name__ == "__main__":
    main()
