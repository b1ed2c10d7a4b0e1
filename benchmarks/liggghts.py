"""Throughput of LIGGGHTS 3.8 on the paper scene (N = 1980) from the same settled state.

    python benchmarks/liggghts.py [--steps 5000] [--settled-dir results] [--liggghts liggghts]
                                  [--rounds R]

For mu = 0 and 0.3 writes the settled state of ``results/paper_mu{mu}/settled.nc`` (settled
here first when the workflow has not made it) as a LIGGGHTS data file, runs
``benchmarks/liggghts/in.bench`` on one MPI rank (a warm-up of 100 steps, then ``--steps``
steps at dt = 1e-4 s) and prints one JSON line per case in the form of
``benchmarks/throughput.py``: ``{"case", "N", "steps", "dt", "seconds",
"particle_steps_per_s"}``, ``seconds`` being LIGGGHTS' own "Loop time" of the timed run.

The scene in LIGGGHTS (see the comments of ``in.bench``): the same particles, box walls and
gravity; a Hooke spring-dashpot with Coulomb friction (``gran model hooke/stiffness``,
``tangential history``; frictionless: ``tangential no_history``) whose constant stiffnesses
are granular's at the packing's mean reduced radius ``kn = (2/3) E/(1-nu^2) R_ij`` and, for the
tangential spring, mean ``sqrt(R_ij h)`` of the settled contacts, walls with ``R_ij = R_i``;
the same dashpot rates (``gamma m_ij v``) and friction. LIGGGHTS integrates with velocity
Verlet (it has no Gear predictor-corrector): compare with ``verlet-mu*`` of
``benchmarks/throughput.py`` as well as with ``gear5-mu*``. The tangential history is not
carried over (LIGGGHTS starts its contacts' histories at zero), and the skin is granular's
(0.3 of the largest radius).

Ratios. With ``--rounds R`` (default 3) each round runs, per friction, LIGGGHTS and then
granular's Gear-5 and Verlet (``benchmarks/throughput.py``) on the same state, one after the
other, so that a ratio compares runs made under the same load; the lines of every round are
printed (``"round"``), then per case the best round's throughput, the ratio of the best
rounds, each round's ratio and their median (``{"summary", "case",
"best_particle_steps_per_s", "over_liggghts", "round_ratios", "median_round_ratio"}``); all
saved under benchmarks/results/ (``record.py``).

Debian's ``liggghts`` package (3.8.0) provides the executable: ``apt-get install liggghts``.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DT = 1e-4
WARMUP = 100

sys.path.insert(0, HERE)
from paper_state import settled_state  # noqa: E402
from record import Record  # noqa: E402
from throughput import run_case as granular_case  # noqa: E402


def write_data(state, path, lx, ly):
    """A LIGGGHTS data file (atom_style granular) of a settled state dict."""
    pos, vel, om = state["position"], state["velocity"], state["angular_velocity"]
    r, m = state["radius"], state["mass"]
    rho = m / (4.0 / 3.0 * np.pi * r ** 3)
    ztop = float((pos[:, 2] + r).max()) * 1.5
    with open(path, "w") as fh:
        fh.write("granular: the paper scene's settled state (benchmarks/liggghts.py)\n\n")
        fh.write(f"{len(r)} atoms\n2 atom types\n\n")
        fh.write(f"0.0 {lx:.17g} xlo xhi\n0.0 {ly:.17g} ylo yhi\n0.0 {ztop:.17g} zlo zhi\n\n")
        fh.write("Atoms\n\n")
        for k in range(len(r)):
            fh.write(f"{k + 1} 1 {2 * r[k]:.17g} {rho[k]:.17g} "
                     f"{pos[k, 0]:.17g} {pos[k, 1]:.17g} {pos[k, 2]:.17g}\n")
        fh.write("\nVelocities\n\n")
        for k in range(len(r)):
            fh.write(f"{k + 1} {vel[k, 0]:.17g} {vel[k, 1]:.17g} {vel[k, 2]:.17g} "
                     f"{om[k, 0]:.17g} {om[k, 1]:.17g} {om[k, 2]:.17g}\n")


def stiffnesses(scene, state):
    """``(kn, kn_wall, kt, kt_wall)`` (N/m): granular's Hooke stiffness at the mean reduced
    radius, its tangential stiffness at the mean ``sqrt(R_ij h)`` of the state's contacts."""
    from granular.model.materials import law_coefficients
    kn_coef, kt_coef = law_coefficients(scene.material)
    r, pos = state["radius"], state["position"]
    first, second = state["contact_first"], state["contact_second"]
    pair = second >= 0
    i, j = first[pair], second[pair]
    r_ij = r[i] * r[j] / (r[i] + r[j])
    h = r[i] + r[j] - np.linalg.norm(pos[i] - pos[j], axis=1)
    h = np.clip(h, 0.0, None)
    wall_i = first[~pair]
    labels = list(state["wall_labels"])
    wpos = dict(zip(labels, state["wall_position"]))
    from granular.model.scene import WALL_LABELS
    hw = []
    for a, s in zip(wall_i, second[~pair]):
        lb = WALL_LABELS[-1 - s]
        ax = "xyz".index(lb[0])
        dist = abs(pos[a, ax] - wpos[lb])
        hw.append(max(r[a] - dist, 0.0))
    hw = np.array(hw)
    r_mean = float(r.mean())
    kn = kn_coef * r_mean / 2.0
    kn_w = kn_coef * r_mean
    kt = kt_coef * float(np.sqrt(r_ij * h).mean())
    kt_w = kt_coef * float(np.sqrt(r[wall_i] * hw).mean()) if len(hw) else kt
    return kn, kn_w, kt, kt_w


def loop_time(res, code):
    """``(seconds, procs, steps, atoms)`` of the last "Loop time" line of a finished LAMMPS or
    LIGGGHTS process ``res`` (``subprocess.run``'s result); a failed run raises, showing
    ``code``'s output."""
    if res.returncode != 0:
        raise RuntimeError(f"{code} failed ({res.returncode}):\n{res.stdout[-3000:]}\n"
                           f"{res.stderr[-2000:]}")
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with "
                       r"(\d+) atoms", res.stdout)
    seconds, procs, nsteps, atoms = loops[-1]
    return float(seconds), int(procs), int(nsteps), int(atoms)


def run_case(mu, steps, folder, exe):
    from granular.model.scene import Scene
    scene = Scene.from_mapping({"contact": {"friction": mu}})
    state = settled_state(mu, folder)
    wpos = dict(zip(state["wall_labels"], state["wall_position"]))
    lx, ly = float(wpos["x_max"]), float(wpos["y_max"])
    kn, kn_w, kt, kt_w = stiffnesses(scene, state)
    c = scene.contact
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "settled.data")
        write_data(state, data, lx, ly)
        variables = {"datafile": data, "skin": 0.3 * float(state["radius"].max()),
                     "kn": kn, "knw": kn_w, "kt": kt, "ktw": kt_w,
                     "gn": c.damping_normal, "gt": c.damping_tangential,
                     "mu": mu, "tangential": "history" if mu > 0 else "no_history",
                     "dt": DT, "lx": lx, "ly": ly, "warmup": WARMUP, "steps": steps}
        cmd = [exe, "-in", os.path.join(HERE, "liggghts", "in.bench"), "-log", "none",
               "-nocite"]
        for k, v in variables.items():
            cmd += ["-var", k, str(v)]
        res = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
    seconds, procs, nsteps, atoms = loop_time(res, "LIGGGHTS")
    return {"case": f"liggghts-verlet-mu{mu:g}", "N": atoms, "steps": nsteps, "dt": DT,
            "seconds": round(seconds, 4),
            "particle_steps_per_s": round(atoms * nsteps / seconds),
            "procs": int(procs), "kn": round(kn, 2), "kt": round(kt, 2)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--settled-dir", default="results")
    ap.add_argument("--liggghts", default="liggghts", help="the LIGGGHTS executable")
    ap.add_argument("--rounds", type=int, default=3,
                    help="rounds of LIGGGHTS, granular Gear-5, granular Verlet per friction")
    args = ap.parse_args()
    exe = shutil.which(args.liggghts)
    if exe is None:
        sys.exit(f"LIGGGHTS executable {args.liggghts!r} not found: apt-get install liggghts")
    best, rounds = {}, {}
    with Record("liggghts") as rec:
        for r in range(args.rounds):
            for mu in (0.0, 0.3):
                state = settled_state(mu, args.settled_dir)
                lines = [run_case(mu, args.steps, args.settled_dir, exe)]
                lines += [granular_case(state, mu, scheme, args.steps)
                          for scheme in ("gear5", "verlet")]
                for line in lines:
                    line["round"] = r
                    rec.line(line)
                    rate = line["particle_steps_per_s"]
                    best[line["case"]] = max(best.get(line["case"], 0), rate)
                    rounds.setdefault(line["case"], []).append(rate)
        for case, value in best.items():
            mu = case.rsplit("-mu", 1)[1]
            ref = f"liggghts-verlet-mu{mu}"
            per_round = [round(a / b, 3) for a, b in zip(rounds[case], rounds[ref])]
            rec.line({"summary": True, "case": case, "best_particle_steps_per_s": value,
                      "over_liggghts": round(value / best[ref], 3),
                      "round_ratios": per_round,
                      "median_round_ratio": float(np.median(per_round))})


if __name__ == "__main__":
    main()
