"""The structure study (issue 33, point 1) over the table's ensembles of a results folder:
each member's settled packing measured (granular.studies.structure), beside its Eq. 1
stresses at t = 1 s of compaction.

    PYTHONPATH=$PWD python benchmarks/structure.py [results folder] [output folder]

Defaults: ``results`` and ``/tmp/structure_study``; writes structure.nc, structure.md and
structure.png there (and nothing in the results folder). A member is ``{scene}/`` (seed 1)
or ``ensembles/{scene}/s{seed}/`` with settled.nc and compaction.nc.
"""

import sys
from pathlib import Path

from granular.studies.structure.stages import run_structure

SCENES = ("paper_mu0", "paper_mu0.3")


def members(results):
    """``(scene, seed, settled.nc, compaction.nc)`` of every member found under ``results``."""
    found = []
    for scene in SCENES:
        folders = [(1, results / scene)] + sorted(
            (int(p.name[1:]), p) for p in (results / "ensembles" / scene).glob("s*"))
        found += [(scene, seed, f / "settled.nc", f / "compaction.nc") for seed, f in folders
                  if (f / "settled.nc").exists() and (f / "compaction.nc").exists()]
    return found


if __name__ == "__main__":
    results = Path(sys.argv[1] if len(sys.argv) > 1 else "results")
    out = Path(sys.argv[2] if len(sys.argv) > 2 else "/tmp/structure_study")
    runs = members(results)
    print(f"{len(runs)} members")
    run_structure(runs, out / "structure.nc", out / "structure.md", out / "structure.png")
    print((out / "structure.md").read_text())
