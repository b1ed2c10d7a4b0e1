"""The engines study's dataset: every run's table quantities, per engine, scene and seed, and
each engine's paired difference from this project's.

Units: quantities SI (:data:`granular.analysis.quantities.QUANTITIES`); ``difference`` and
``difference_se`` in units of the reference engine's ensemble standard deviation (1).
"""

import numpy as np
import xarray as xr

from ...analysis.quantities import QUANTITIES
from ...io.variables import variable, variables
from ..sensitivity.summary import MATTERS, SIGNIFICANT, paired_shifts

REFERENCE = "granular"
"""The engine the others are compared with."""


def engines_dataset(values, engines, scenes, info):
    """The dataset over ``engine`` (:data:`REFERENCE` first), ``scene``, ``seed`` and
    ``quantity``: ``values[(engine, scene, seed)]`` are a run's quantities (a dict);
    ``info[engine]`` describes how it ran (a short text). Adds ``difference`` and
    ``difference_se`` (the paired shifts of
:func:`~granular.studies.sensitivity.summary.paired_shifts`)."""
    names = [REFERENCE] + [e for e in engines if e != REFERENCE]
    seeds, grids, diff, err = paired_shifts(values, names, scenes, QUANTITIES)
    ds = xr.Dataset(variables("engines", {q.name: grids[q.name] for q in QUANTITIES}))
    ds["difference"] = variable("difference", diff, dataset="engines")
    ds["difference_se"] = variable("difference_se", err, dataset="engines")
    ds.attrs.update(significant=SIGNIFICANT, matters=MATTERS)
    return ds.assign_coords(variables("engines", {
        "engine": np.array(names, dtype=object), "scene": np.array(scenes, dtype=object),
        "seed": np.array(seeds), "quantity": np.array([q.name for q in QUANTITIES],
                                                     dtype=object),
        "engine_run": np.array([info.get(e, "") for e in names], dtype=object)}))
