"""Whether the rank count changes the settled packing: the engines study's members settled by
LAMMPS on 1 and on 2 MPI ranks (and by this project's engine), compared in the height and the
solid fraction of the settled state.

    snakemake -c all results/studies/engines/lammps-2ranks/paper_mu0.3/s{1,2,3,4}/settled.nc \\
        --configfile config/config.yaml ranks.yaml      # ranks.yaml: studies.engines.ranks: [1, 2]
    python benchmarks/ranks.py [--results results] [--scene paper_mu0.3] [--seeds 1 2 3 4]

Per engine and seed: ``{"engine", "scene", "seed", "height_m", "solid_fraction",
"settle_time_s", "positions_equal_lammps_1rank"}`` (the height is the top of the highest
particle, the solid fraction the particles' volume over the box the walls and that height
bound); then per engine the mean
and standard deviation, and the paired difference from LAMMPS on one rank in standard
deviations of its members (``granular.studies.sensitivity.summary.shift``). MPI runs are not
bit-identical: the same packing is expected only statistically. Saved under
benchmarks/results/ (``record.py``).
"""

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from record import Record  # noqa: E402

ENGINES = ("lammps", "lammps-2ranks", "granular")


def measures(path):
    """``(height (m), solid fraction, settle time (s), positions (m))`` of a settled state
    file."""
    from granular.io import datasets
    ds = datasets.open_dataset(path, "settle")
    s = datasets.state_from_dataset(ds)
    pos, r = s["position"], s["radius"]
    height = float((pos[:, 2] + r).max())
    walls = dict(zip(s["wall_labels"], s["wall_position"]))
    area = (walls["x_max"] - walls["x_min"]) * (walls["y_max"] - walls["y_min"])
    solid = float((4.0 / 3.0 * np.pi * r ** 3).sum() / (area * (height - walls["z_min"])))
    return height, solid, float(ds["time"].values[-1]), pos


def main():
    from granular.studies.sensitivity.summary import shift
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default="results")
    ap.add_argument("--scene", default="paper_mu0.3")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    args = ap.parse_args()
    got = {}
    with Record("ranks") as rec:
        for engine in ENGINES:
            for seed in args.seeds:
                path = os.path.join(args.results, "studies", "engines", engine, args.scene,
                                    f"s{seed}", "settled.nc")
                h, phi, t, pos = measures(path)
                got[(engine, seed)] = (h, phi, pos)
                same = bool(np.array_equal(pos, got[("lammps", seed)][2]))
                rec.line({"engine": engine, "scene": args.scene, "seed": seed, "height_m": h,
                          "solid_fraction": phi, "settle_time_s": t,
                          "positions_equal_lammps_1rank": same})
        for engine in ENGINES:
            for k, name in enumerate(("height_m", "solid_fraction")):
                v = np.array([got[(engine, s)][k] for s in args.seeds])
                ref = np.array([got[("lammps", s)][k] for s in args.seeds])
                d, se = shift(v, ref, ref)
                rec.line({"summary": True, "engine": engine, "quantity": name,
                          "mean": float(v.mean()), "std": float(v.std(ddof=1)),
                          "vs_lammps_1rank_sd": None if engine == "lammps" else round(d, 2),
                          "se": None if engine == "lammps" else round(se, 2)})


if __name__ == "__main__":
    main()
