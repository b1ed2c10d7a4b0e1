"""Time to solution: settling the paper scene to 1e-5 J of translational kinetic energy on one
core, this project's engine beside LAMMPS 2025 and LIGGGHTS 3.8, from the same initial state.

    taskset -c 1 python benchmarks/settle.py [--frictions 0 0.3] [--no-peers] [--no-reference]

Per friction: the paper scene's generated grid (seed 1) is settled until its translational
kinetic energy stays below 1e-5 J for 0.5 s (``settle: {kinetic_energy_threshold: 1e-5,
energy: translational}``, checked every 0.01 s), by

- granular Gear-5 and velocity Verlet, each with ``dt: auto`` and with dt = 1e-4 s;
- LAMMPS (the lammps engine, :mod:`granular.lammps.runs`: the same law, Hooke's stiffness
  binned within 1e-3, one MPI rank) and LIGGGHTS (``gran model hooke/stiffness`` at the
  packing's mean stiffness, ``benchmarks/liggghts/in.settle``), both velocity Verlet at
  dt = 1e-4 s, with the same rule checked every 0.01 s in their own input loop;
- and, for the accuracy, each scheme at a quarter of its auto dt (the reference).

Each line: ``{"case", "mu", "dt", "wall_s", "settle_time_s", "steps", "N",
"particle_steps_per_s", "height_m", "sigma33_pa"}``, the height the top of the highest
particle, sigma33 Eq. 1 over the box the settled packing fills; then per case the relative
differences of both from its scheme's reference (``"vs_reference"``; the peers' against
Verlet's). A settled packing is chaotic in its start: two dt give two packings, so the
differences hold the ensemble's spread as well as the step's error (the table's ensembles
give that spread: results/tables/stress_tensors.md). Saved under benchmarks/results/.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from record import Record  # noqa: E402

SETTLE = {"kinetic_energy_threshold": 1e-5, "energy": "translational", "window": 0.5,
          "max_time": 30.0, "sample_interval": 0.01, "snapshot_times": []}
PEER_DT = 1e-4


def scene(mu, scheme, dt, engine="granular"):
    from granular.model.scene import Scene
    return Scene.from_mapping({"contact": {"friction": mu}, "settle": SETTLE,
                               "integrator": {"scheme": scheme, "dt": dt},
                               "engine": {"name": engine, "ranks": 1},
                               "checkpoint": {"interval": None}})


def measures(state):
    """``(height (m), sigma33 (Pa))`` of a settled state."""
    from granular.analysis import stress
    height = float((state["position"][:, 2] + state["radius"]).max())
    return height, float(stress.eq1(state)[2, 2])


def line(case, mu, dt, wall, t_end, n, state):
    height, s33 = measures(state)
    steps = int(round(t_end / dt))
    return {"case": case, "mu": mu, "dt": dt, "wall_s": round(wall, 2),
            "settle_time_s": round(t_end, 4), "steps": steps, "N": n,
            "particle_steps_per_s": round(n * steps / wall), "height_m": height,
            "sigma33_pa": s33}


def granular_case(mu, scheme, dt):
    from granular.engine import runs
    from granular.engine.initial import contact_free_state
    from granular.model import generate
    sc = scene(mu, scheme, dt)
    start = contact_free_state(sc, generate.particles(sc))
    t0 = time.perf_counter()
    res = runs.settle(sc, start, progress_every=60.0)
    wall = time.perf_counter() - t0
    label = "auto" if dt == "auto" else f"{dt:g}"
    return line(f"granular-{scheme}-dt{label}", mu, res.dt, wall, float(res.time[-1]),
                len(start["radius"]), res.state)


def lammps_case(mu):
    from granular.engine.initial import contact_free_state
    from granular.lammps import runs
    from granular.model import generate
    sc = scene(mu, "verlet", PEER_DT, "lammps")
    start = contact_free_state(sc, generate.particles(sc))
    t0 = time.perf_counter()
    res, _ = runs.settle(sc, start, progress_every=60.0)
    wall = time.perf_counter() - t0
    return line("lammps-verlet-dt0.0001", mu, res.dt, wall, float(res.time[-1]),
                len(start["radius"]), res.state)


def liggghts_case(mu, exe):
    """LIGGGHTS from the same grid, its settle loop in ``in.settle``; the settled atoms come
    back through a dump (:mod:`granular.lammps.dumps`)."""
    from granular.engine.initial import contact_free_state
    from granular.lammps import dumps
    from granular.model import generate

    from liggghts import write_data
    sc = scene(mu, "verlet", PEER_DT)
    start = contact_free_state(sc, generate.particles(sc))
    kn, kn_w, kt, kt_w = mean_stiffnesses(sc, start)
    c = sc.contact
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "grid.data")
        write_data(start, data, 0.7, 0.6)
        variables = {"datafile": data, "skin": 0.3 * float(start["radius"].max()),
                     "kn": kn, "knw": kn_w, "kt": kt, "ktw": kt_w,
                     "gn": c.damping_normal, "gt": c.damping_tangential, "mu": mu,
                     "tangential": "history" if mu > 0 else "no_history", "dt": PEER_DT,
                     "lx": 0.7, "ly": 0.6, "every": int(round(SETTLE["sample_interval"] / PEER_DT)),
                     "threshold": SETTLE["kinetic_energy_threshold"],
                     "window": int(round(SETTLE["window"] / SETTLE["sample_interval"])),
                     "samples": int(round(SETTLE["max_time"] / SETTLE["sample_interval"]))}
        cmd = [exe, "-in", os.path.join(HERE, "liggghts", "in.settle"), "-log", "none",
               "-nocite"]
        for k, v in variables.items():
            cmd += ["-var", k, str(v)]
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        wall = time.perf_counter() - t0
        if res.returncode != 0:
            raise RuntimeError(f"LIGGGHTS failed:\n{res.stdout[-3000:]}\n{res.stderr[-2000:]}")
        frame = dumps.frames(os.path.join(tmp, "settled.dump"))[0]
    state = {"position": np.stack([frame.columns[x] for x in "xyz"], axis=1),
             "radius": frame.columns["radius"], "mass": frame.columns["mass"],
             "velocity": np.zeros((len(frame.columns["radius"]), 3)),
             "contact_first": np.zeros(0, int), "contact_second": np.zeros(0, int),
             "contact_force": np.zeros((0, 3)), "contact_point": np.zeros((0, 3)),
             "wall_labels": [], "wall_position": []}
    height = float((state["position"][:, 2] + state["radius"]).max())
    out = line("liggghts-verlet-dt0.0001", mu, PEER_DT, wall, frame.step * PEER_DT,
               len(state["radius"]), state)
    out["height_m"], out["sigma33_pa"] = height, None    # (its dump has no contacts)
    if "converged" not in res.stdout:
        out["settled"] = False
    return out


def mean_stiffnesses(sc, state):
    """LIGGGHTS' constant stiffnesses: granular's at the packing's mean radius (the grid has
    no contacts, so the tangential one at the mean sqrt(R h) of a 1 % overlap)."""
    from granular.model.materials import law_coefficients
    kn_coef, kt_coef = law_coefficients(sc.material)
    r = float(state["radius"].mean())
    h = 0.01 * r
    return (kn_coef * r / 2.0, kn_coef * r, kt_coef * np.sqrt(r / 2.0 * h),
            kt_coef * np.sqrt(r * h))


def auto_dt(mu, scheme):
    from granular.engine.initial import contact_free_state
    from granular.model import generate
    from granular.model.timestep import align_dt, choose_dt
    sc = scene(mu, scheme, "auto")
    s = contact_free_state(sc, generate.particles(sc))
    dt, _ = choose_dt(sc, s["position"], s["velocity"], s["radius"], s["mass"])
    return align_dt(dt, SETTLE["sample_interval"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frictions", type=float, nargs="+", default=[0.0, 0.3])
    ap.add_argument("--no-peers", action="store_true", help="only this project's engine")
    ap.add_argument("--no-reference", action="store_true", help="no dt/4 references")
    ap.add_argument("--liggghts", default="liggghts")
    args = ap.parse_args()
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    exe = shutil.which(args.liggghts)
    with Record("settle") as rec:
        for mu in args.frictions:
            rows = {}
            for scheme in ("gear5", "verlet"):
                for dt in ("auto", PEER_DT):
                    rows[(scheme, dt)] = granular_case(mu, scheme, dt)
                    rec.line(rows[(scheme, dt)])
                if not args.no_reference:
                    rows[(scheme, "ref")] = granular_case(mu, scheme, auto_dt(mu, scheme) / 4)
                    rows[(scheme, "ref")]["case"] += "-reference"
                    rec.line(rows[(scheme, "ref")])
            if not args.no_peers:
                rows[("verlet", "lammps")] = lammps_case(mu)
                rec.line(rows[("verlet", "lammps")])
                if exe:
                    rows[("verlet", "liggghts")] = liggghts_case(mu, exe)
                    rec.line(rows[("verlet", "liggghts")])
            for (scheme, dt), row in rows.items():
                ref = rows.get((scheme, "ref"))
                if ref is None or dt == "ref":
                    continue
                diff = {"height": row["height_m"] / ref["height_m"] - 1}
                if row["sigma33_pa"] is not None:
                    diff["sigma33"] = row["sigma33_pa"] / ref["sigma33_pa"] - 1
                rec.line({"vs_reference": True, "case": row["case"], "mu": mu,
                          "reference": ref["case"],
                          **{k: round(v, 5) for k, v in diff.items()}})


if __name__ == "__main__":
    main()
