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


def labelled_dataset(values, labels, scenes, section, dim, described, description, reference):
    """The dataset over ``dim`` (``reference`` first, then the other ``labels``), ``scene``,
    ``seed`` and ``quantity`` of section ``section`` (:mod:`granular.io.variables`):
    ``values[(label, scene, seed)]`` are a run's quantities (a dict), ``description[label]``
    a short text, the coordinate ``described``. Adds ``difference`` and ``difference_se``
    (the paired shifts from ``reference`` of
    :func:`~granular.studies.sensitivity.summary.paired_shifts`)."""
    names = [reference] + [e for e in labels if e != reference]
    seeds, grids, diff, err = paired_shifts(values, names, scenes, QUANTITIES)
    ds = xr.Dataset(variables(section, {q.name: grids[q.name] for q in QUANTITIES}))
    ds["difference"] = variable("difference", diff, dataset=section)
    ds["difference_se"] = variable("difference_se", err, dataset=section)
    ds.attrs.update(significant=SIGNIFICANT, matters=MATTERS)
    return ds.assign_coords(variables(section, {
        dim: np.array(names, dtype=object), "scene": np.array(scenes, dtype=object),
        "seed": np.array(seeds), "quantity": np.array([q.name for q in QUANTITIES],
                                                     dtype=object),
        described: np.array([description.get(e, "") for e in names], dtype=object)}))


def engines_dataset(values, engines, scenes, info):
    """The dataset over ``engine`` (:data:`REFERENCE` first), ``scene``, ``seed`` and
    ``quantity``: ``values[(engine, scene, seed)]`` are a run's quantities (a dict);
    ``info[engine]`` describes how it ran (a short text); with ``difference`` and
    ``difference_se`` (:func:`labelled_dataset`)."""
    return labelled_dataset(values, engines, scenes, "engines", "engine", "engine_run", info,
                            REFERENCE)
