"""Throughput of LAMMPS 2025 (the lammps engine's deck) beside this project's engine, from the
same settled state.

    python benchmarks/lammps.py [--rounds 3] [--steps 3000] [--large] [--large-steps 100]
                                [--settled-dir results]

The paper scene (N = 1980, mu = 0 and 0.3, ``results/paper_mu{mu}/settled.nc``, settled here
when the workflow has not made it): per round and friction, LAMMPS on 1 and on 2 MPI ranks
(the deck of :mod:`granular.lammps.deck`: the same law, Hooke binned within the default
tolerances, the walls as per-group ``fix wall/gran ... contacts``, velocity Verlet; the wheel's
``lmp`` under its ``mpiexec``), then granular's Gear-5 and Verlet on one thread
(``benchmarks/throughput.py``), one after the other, so that a ratio compares runs made under
the same load. LAMMPS' time is its own "Loop time" of ``--steps`` steps after 100 of warm-up,
at dt = 1e-4 s (10 of warm-up at large N). With ``--large``: the tiled N = 506 880 packing of
``benchmarks/scaling.py`` (mu = 0.3), LAMMPS on 1 and 2 ranks against granular Gear-5 on 1
and 2 threads.

Each line: ``{"case", "N", "steps", "dt", "seconds", "particle_steps_per_s", "round"}`` (and
``"ranks"`` or ``"threads"``); then per case the best round, its ratio to LAMMPS on one rank
best against best, and each round's ratio: ``{"summary", "case",
"best_particle_steps_per_s", "over_lammps_1rank", "round_ratios"}``. Saved under
benchmarks/results/ (``record.py``).
"""

import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DT = 1e-4
WARMUP = 100

sys.path.insert(0, HERE)
from liggghts import loop_time  # noqa: E402
from paper_state import settled_state  # noqa: E402
from record import Record  # noqa: E402
from throughput import run_case as granular_case  # noqa: E402

MEAN = {"stiffness_tolerance": 0.1, "wall_stiffness_tolerance": 0.1}
"""Tolerances that give one atom type and one wall group: Hooke at one stiffness for the pairs
and one for the walls (7.7 % off at the extreme radii), as a hand-written deck has it."""


def lammps_case(state, mu, steps, ranks, label, tolerances=None, warmup=WARMUP):
    """LAMMPS on ``ranks`` ranks from ``state``: its loop time of ``steps`` steps, the deck of
    the lammps engine (with ``tolerances``, :data:`MEAN` for one type and group)."""
    from granular.lammps import deck
    from granular.lammps.runs import launcher_command
    from granular.model.scene import Scene
    sc = Scene.from_mapping({"contact": {"friction": mu},
                             "integrator": {"scheme": "verlet", "dt": DT},
                             "engine": {"name": "lammps", **(tolerances or {})}})
    d = deck.build(sc, state, DT)
    lmp = os.path.join(os.path.dirname(sys.executable), "lmp")
    with tempfile.TemporaryDirectory() as tmp:
        lo, hi = deck.box(state)
        with open(os.path.join(tmp, "state.data"), "w") as fh:
            fh.write(deck.data_file(state, d.binning, lo, hi))
        with open(os.path.join(tmp, "in.bench"), "w") as fh:
            fh.write(d.text + f"run {warmup}\nrun {steps}\n")
        cmd = launcher_command("mpiexec", ranks) + [lmp, "-in", "in.bench", "-log", "none",
                                                     "-nocite"]
        res = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp,
                             env={**os.environ, "OMP_NUM_THREADS": "1"})
    seconds, procs, nsteps, atoms = loop_time(res, "LAMMPS")
    return {"case": label, "N": atoms, "steps": nsteps, "dt": DT, "ranks": int(procs),
            "seconds": round(seconds, 4), "particle_steps_per_s": round(atoms * nsteps / seconds),
            "atom_types": d.binning.n, "wall_groups": d.binning.groups}


def granular_threads(state, mu, steps, threads):
    """granular Gear-5 on ``threads`` threads (a process of its own: numba's thread count
    is fixed per process)."""
    code = ("import json,sys; sys.path.insert(0, %r); from throughput import run_case; "
            "from granular.engine import parallel; import numpy as np; "
            "s = dict(np.load(sys.argv[1], allow_pickle=True)); s['wall_labels'] = "
            "list(s['wall_labels']); parallel.set_threads(%d); "
            "print(json.dumps(run_case(s, %r, 'gear5', %d)))" % (HERE, threads, mu, steps))
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "state.npz")
        np.savez(path, **{k: np.asarray(v) for k, v in state.items()})
        res = subprocess.run([sys.executable, "-c", code, path], capture_output=True, text=True,
                             env={**os.environ, "NUMBA_NUM_THREADS": str(threads)})
    if res.returncode != 0:
        raise RuntimeError(res.stderr[-3000:])
    import json
    line = json.loads(res.stdout.strip().splitlines()[-1])
    line["case"] = f"gear5-mu{mu:g}-{threads}threads"
    line["threads"] = threads
    return line


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--settled-dir", default="results")
    ap.add_argument("--large", action="store_true", help="also the tiled N = 506 880 case")
    ap.add_argument("--large-steps", type=int, default=100)
    args = ap.parse_args()
    best, rounds = {}, {}
    with Record("lammps") as rec:
        def keep(line, r, ref):
            line["round"] = r
            rec.line(line)
            best[line["case"]] = max(best.get(line["case"], 0), line["particle_steps_per_s"])
            rounds.setdefault(line["case"], []).append((line["particle_steps_per_s"], ref))

        for r in range(args.rounds):
            for mu in (0.0, 0.3):
                state = settled_state(mu, args.settled_dir)
                ref = f"lammps-mu{mu:g}-1rank"
                keep(lammps_case(state, mu, args.steps, 1, ref), r, ref)
                keep(lammps_case(state, mu, args.steps, 2, f"lammps-mu{mu:g}-2ranks"), r, ref)
                keep(lammps_case(state, mu, args.steps, 1, f"lammps-mu{mu:g}-1rank-1type",
                                 MEAN), r, ref)
                for scheme in ("gear5", "verlet"):
                    keep(granular_case(state, mu, scheme, args.steps), r, ref)
        if args.large:
            from scaling import tile
            state = tile(settled_state(0.3, args.settled_dir), 16, 16)
            ref = "lammps-mu0.3-N506880-1rank"
            keep(lammps_case(state, 0.3, args.large_steps, 1, ref, warmup=10), 0, ref)
            keep(lammps_case(state, 0.3, args.large_steps, 2, "lammps-mu0.3-N506880-2ranks",
                             warmup=10), 0, ref)
            for t in (1, 2):
                line = granular_threads(state, 0.3, args.large_steps, t)
                line["case"] = f"gear5-mu0.3-N506880-{t}threads"
                keep(line, 0, ref)
        by_round = {}
        for case, rows in rounds.items():
            for k, (rate, ref) in enumerate(rows):
                by_round.setdefault((ref, k), {})[case] = rate
        for case, value in best.items():
            ref = rounds[case][0][1]
            ratios = [round(by_round[(ref, k)][case] / by_round[(ref, k)][ref], 3)
                      for k in range(len(rounds[case])) if ref in by_round[(ref, k)]]
            rec.line({"summary": True, "case": case, "best_particle_steps_per_s": value,
                      "over_lammps_1rank": round(value / best[ref], 3), "round_ratios": ratios})


if __name__ == "__main__":
    main()
