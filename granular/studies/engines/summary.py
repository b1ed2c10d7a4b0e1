"""The engines study's dataset: every run's table quantities, per engine, scene and seed, and
each engine's paired difference from this project's.

Units: quantities SI (:data:`granular.analysis.quantities.QUANTITIES`); ``difference`` and
``difference_se`` in units of the reference engine's ensemble standard deviation (1).
"""

import numpy as np
import xarray as xr

from ...analysis.quantities import QUANTITIES
from ...io.variables import variable, variables
from ..sensitivity.summary import MATTERS, SIGNIFICANT, shift

REFERENCE = "granular"
"""The engine the others are compared with."""


def engines_dataset(values, engines, scenes, info):
    """The dataset over ``engine`` (:data:`REFERENCE` first), ``scene``, ``seed`` and
    ``quantity``: ``values[(engine, scene, seed)]`` are a run's quantities (a dict);
    ``info[engine]`` describes how it ran (a short text). Adds ``difference`` and
    ``difference_se`` (the paired shift of :func:`~granular.studies.sensitivity.summary.shift`)."""
    names = [REFERENCE] + [e for e in engines if e != REFERENCE]
    seeds = sorted({k[2] for k in values})
    shape = (len(names), len(scenes), len(seeds))
    grids = {q.name: np.full(shape, np.nan) for q in QUANTITIES}
    for (e, scene, seed), got in values.items():
        at = (names.index(e), scenes.index(scene), seeds.index(seed))
        for q in QUANTITIES:
            grids[q.name][at] = got.get(q.name, np.nan)
    diff = np.full((len(names), len(scenes), len(QUANTITIES)), np.nan)
    err = np.full_like(diff, np.nan)
    for a in range(1, len(names)):
        for b in range(len(scenes)):
            for c, q in enumerate(QUANTITIES):
                g = grids[q.name]
                ran = np.isfinite(g[a, b])
                diff[a, b, c], err[a, b, c] = shift(g[a, b][ran], g[0, b][ran], g[0, b])
    ds = xr.Dataset(variables("engines", {q.name: grids[q.name] for q in QUANTITIES}))
    ds["difference"] = variable("difference", diff, dataset="engines")
    ds["difference_se"] = variable("difference_se", err, dataset="engines")
    ds.attrs.update(significant=SIGNIFICANT, matters=MATTERS)
    return ds.assign_coords(variables("engines", {
        "engine": np.array(names, dtype=object), "scene": np.array(scenes, dtype=object),
        "seed": np.array(seeds), "quantity": np.array([q.name for q in QUANTITIES],
                                                     dtype=object),
        "engine_run": np.array([info.get(e, "") for e in names], dtype=object)}))
