"""Another code's run as this project's datasets, file to file: ``granular import lammps|liggghts``
(:mod:`granular.lammps.imports` reads the dumps).

One atom dump and one pair dump give a state file with the variables of ``settled.nc``
(``granular_stage`` "settle", so that spheres, field and the state figures take it; its one
sample and snapshot are the state itself, at its time); a
series gives a compaction file (``granular_stage`` "compact": Eq. 1 and Eq. 2 over time, the
wall reactions and the final state), which the table and the compaction figures take. The box
and its walls come from the scene; the dumps' own bytes (their SHA-256) go into the dataset's
parameters, so that its id changes with them. The dataset records where it came from
(``imported_from``, ``imported_files``).

Units: SI.
"""

import hashlib

import numpy as np

from ..engine.results import CompactResult, SettleResult
from ..io import datasets
from ..lammps import dumps, imports
from ..lammps.runs import law
from .params import parameters, stage_code


def _digest(paths):
    h = hashlib.sha256()
    for p in paths:
        with open(p, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()[:16]


def run_import(kind, scene, atoms, pairs, out, dt=None):
    """Write ``out`` from the dumps ``atoms`` and ``pairs`` (a file each, globs of a series,
    or lists of files) of a ``kind`` run ("lammps" or "liggghts") of the box of ``scene``: a
    state file for one step, a compaction file for several. ``dt`` (s) times dumps without
    ``ITEM: TIME``. Returns the dataset id."""
    files = dumps.paths_of(atoms) + dumps.paths_of(pairs)
    walls = {lb: scene.box.bound(lb) for lb in scene.box.walls}
    if scene.compact.wall not in walls:       # (placed by its contacts, where it has any)
        bound = scene.box.bound(scene.compact.wall)
        walls[scene.compact.wall] = np.nan if bound is None else bound
    states = imports.series(kind, atoms, pairs, walls, law(scene), dt)
    stage = "import-state" if len(states) == 1 else "import-series"
    params = parameters(scene, stage, kind=kind, dt=dt, files=_digest(files))
    attrs = {"imported_from": kind, "imported_files": " ".join(files)}
    if len(states) == 1:
        s = states[0]
        ke = np.array([imports.kinetic_energy(s)])
        trans = np.array([imports.kinetic_energy(s, rotation=False)])
        result = SettleResult(s, np.array([s["time"]]), ke, trans,
                              {s["time"]: (s["time"], s["position"])}, dt or 0.0)
        ds = datasets.settle_dataset(result).assign_attrs(attrs)
        return datasets.write(ds, out, "settle", params,
                              title=f"{scene.name}: a {kind} state, imported",
                              code=stage_code(stage))
    rows = imports.compaction_rows(states)
    t = np.array([s["time"] for s in states])
    weight = float(states[0]["mass"].sum() * np.linalg.norm(scene.gravity))
    result = CompactResult(states[-1], t - t[0], rows["wall_force"], rows["wall_position"],
                           rows["lower"], rows["upper"], rows["eq1"], rows["ke"], weight,
                           dt if dt else float(np.diff(t).min()))
    ds = datasets.compaction_dataset(result).assign_attrs(attrs)
    return datasets.write(ds, out, "compact", params,
                          title=f"{scene.name}: a {kind} series, imported",
                          code=stage_code(stage))
