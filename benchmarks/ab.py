"""A/B throughput of two source trees of granular on the paper scene, alternating in one run.

    python benchmarks/ab.py --old OLD_TREE [--new NEW_TREE] [--rounds 5] [--steps 3000]
                            [--liggghts] [--settled-dir results]

A tree is a checkout's root (its ``granular/`` package is imported through ``PYTHONPATH``;
e.g. ``git worktree add /tmp/old <commit>``). Each round runs, for mu = 0.3 and 0, the case
of ``benchmarks/throughput.py`` (Gear-5, dt = 1e-4 s, one thread, from the same settled
state, warm-up excluded) once in each tree, each in a fresh process, old first in even
rounds and new first in odd ones, and with ``--liggghts`` LIGGGHTS 3.8 on the same state
first (``benchmarks/liggghts.py``). A tree's numba cache is warmed before the first round.
Prints (and saves under benchmarks/results/, ``record.py``) one JSON line per run, then per
case ``{"summary", "case", "best_old", "best_new", "new_over_old", "round_ratios",
"median_round_ratio"}`` and, with LIGGGHTS, each tree's best-against-best and median
per-round ratio to it. Ratios are of runs in the same round, so a slow spell of the machine
falls on both.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from paper_state import settled_state  # noqa: E402
from record import Record  # noqa: E402

DT = 1e-4

CHILD = r"""
import json, os, sys, time
os.environ.setdefault("NUMBA_NUM_THREADS", "1")
import numpy as np
try:                                  # the layered package
    from granular.engine.engine import Engine, WallSet
    from granular.model.scene import Scene
    of_state = WallSet.of_state
except ImportError:                   # a tree from before it
    from granular.simulate import Engine, walls_of_state as of_state
    from granular.scene import Scene
mu, steps, source, dt = float(sys.argv[1]), int(sys.argv[2]), sys.argv[3], float(sys.argv[4])
with np.load(source, allow_pickle=False) as f:
    state = {k: f[k] for k in f.files}
state["wall_labels"] = [str(s) for s in state["wall_labels"]]
scene = Scene.from_mapping({"contact": {"friction": mu},
                            "integrator": {"scheme": "gear5", "dt": dt}})
eng = Engine(scene, state, of_state(state))
eng.run(50 * dt, 1.0)
t0 = time.perf_counter()
eng.run(steps * dt, 1.0)
s = time.perf_counter() - t0
print(json.dumps({"N": eng.n, "seconds": round(s, 4),
                  "particle_steps_per_s": round(eng.n * steps / s)}))
"""

KEYS = ("position", "velocity", "angular_velocity", "radius", "mass", "contact_first",
        "contact_second", "tangential_displacement", "wall_labels", "wall_position")


def run_tree(tree, mu, steps, source):
    env = dict(os.environ, PYTHONPATH=os.path.abspath(tree))
    res = subprocess.run([sys.executable, "-c", CHILD, str(mu), str(steps), source, str(DT)],
                         capture_output=True, text=True, env=env, cwd=tempfile.gettempdir())
    if res.returncode != 0:
        raise RuntimeError(f"{tree}: {res.stderr.strip()[-2000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", required=True, help="root of the tree to compare against")
    ap.add_argument("--new", default=os.path.dirname(HERE), help="root of the tree measured")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--liggghts", action="store_true", help="LIGGGHTS in every round too")
    ap.add_argument("--settled-dir", default=os.path.join(os.path.dirname(HERE), "results"))
    args = ap.parse_args()
    trees = {"old": args.old, "new": args.new}
    rates = {}
    with tempfile.TemporaryDirectory() as tmp, Record("ab") as rec:
        sources = {}
        for mu in (0.3, 0.0):
            state = settled_state(mu, args.settled_dir)
            sources[mu] = os.path.join(tmp, f"settled_mu{mu:g}.npz")
            np.savez(sources[mu], **{k: (np.array(state[k], dtype=str) if k == "wall_labels"
                                         else state[k]) for k in KEYS})
            for tree in trees.values():
                run_tree(tree, mu, 100, sources[mu])          # warm the tree's numba cache
        if args.liggghts:
            import shutil

            import liggghts
            exe = shutil.which("liggghts")
            if exe is None:
                sys.exit("LIGGGHTS executable not found: apt-get install liggghts")
        for r in range(args.rounds):
            for mu in (0.3, 0.0):
                order = ("old", "new") if r % 2 == 0 else ("new", "old")
                if args.liggghts:
                    line = liggghts.run_case(mu, args.steps, args.settled_dir, exe)
                    line.update(round=r)
                    rec.line(line)
                    rates.setdefault(("liggghts", mu), []).append(line["particle_steps_per_s"])
                for name in order:
                    line = dict(run_tree(trees[name], mu, args.steps, sources[mu]),
                                case=f"gear5-mu{mu:g}", tree=name, round=r, steps=args.steps)
                    rec.line(line)
                    rates.setdefault((name, mu), []).append(line["particle_steps_per_s"])
        for mu in (0.3, 0.0):
            old, new = np.array(rates["old", mu]), np.array(rates["new", mu])
            out = {"summary": True, "case": f"gear5-mu{mu:g}", "best_old": int(old.max()),
                   "best_new": int(new.max()), "new_over_old": round(new.max() / old.max(), 3),
                   "round_ratios": [round(x, 3) for x in new / old],
                   "median_round_ratio": round(float(np.median(new / old)), 3)}
            if args.liggghts:
                lig = np.array(rates["liggghts", mu])
                for name, x in (("old", old), ("new", new)):
                    out[f"{name}_over_liggghts"] = round(x.max() / lig.max(), 3)
                    out[f"{name}_median_round_over_liggghts"] = round(float(np.median(x / lig)), 3)
            rec.line(out)


if __name__ == "__main__":
    main()
