"""The wall-share study's dataset: every run's table quantities per variant of the tangential
law, scene and seed, each variant's paired difference from this project's law, and the
paper's values.

Units: quantities SI (:data:`granular.analysis.quantities.QUANTITIES`, compression negative);
``difference`` and ``difference_se`` in standard deviations of the reference law's ensemble
(1); ``paper_<quantity>`` in the quantity's unit.
"""

import numpy as np
import xarray as xr

from ...analysis.quantities import QUANTITIES
from ...analysis.tables import paper_value
from ...io.variables import variable, variables
from ..sensitivity.summary import MATTERS, SIGNIFICANT, paired_shifts

REFERENCE = "granular"
"""The variant the others are compared with: the scenes' own members (this project's law)."""


def wall_share_dataset(values, variants, scenes, laws, reference, cases):
    """The dataset over ``tangential`` (:data:`REFERENCE` first), ``scene``, ``seed`` and
    ``quantity``: ``values[(variant, scene, seed)]`` are a run's quantities (a dict);
    ``laws[variant]`` its ``contact.tangential`` fields as text; ``reference`` the
    ``paper_reference.nc`` dataset and ``cases[scene]`` the paper's case of a scene (or
    None). Adds ``difference`` and ``difference_se`` (the paired shifts of
    :func:`~granular.studies.sensitivity.summary.paired_shifts`) and ``paper_<quantity>``
    over ``scene``."""
    names = [REFERENCE] + [v for v in variants if v != REFERENCE]
    seeds, grids, diff, err = paired_shifts(values, names, scenes, QUANTITIES)
    paper = np.array([[paper_value(reference, cases.get(s), q.name) for q in QUANTITIES]
                      for s in scenes])
    ds = xr.Dataset(variables("wall_share", {q.name: grids[q.name] for q in QUANTITIES}))
    ds["difference"] = variable("difference", diff, dataset="wall_share")
    ds["difference_se"] = variable("difference_se", err, dataset="wall_share")
    for k, q in enumerate(QUANTITIES):
        ds[f"paper_{q.name}"] = variable(f"paper_{q.name}", paper[:, k], dataset="wall_share")
    ds.attrs.update(significant=SIGNIFICANT, matters=MATTERS)
    return ds.assign_coords(variables("wall_share", {
        "tangential": np.array(names, dtype=object), "scene": np.array(scenes, dtype=object),
        "seed": np.array(seeds), "quantity": np.array([q.name for q in QUANTITIES],
                                                     dtype=object),
        "tangential_law": np.array([laws.get(v, "") for v in names], dtype=object)}))
