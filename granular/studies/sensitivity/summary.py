"""The sensitivity study's dataset: every run's quantities and each variant's shift.

Units: quantities SI (as :data:`granular.analysis.tables.QUANTITIES` and
:data:`granular.analysis.field.FIELD_QUANTITIES`); ``shift`` and ``shift_se`` in units of
the baseline ensemble's standard deviation (1).
"""

import numpy as np
import xarray as xr

from ...analysis.quantities import FIELD_QUANTITIES, QUANTITIES
from ...io.variables import variable, variables

ALL_QUANTITIES = QUANTITIES + FIELD_QUANTITIES
"""The quantities compared, the table's then the field's."""
SIGNIFICANT = 2.0
"""A shift counts as real beyond this many standard errors."""
MATTERS = 1.0
"""A real shift of at least this many ensemble standard deviations matters."""


def shift(variant, baseline, ensemble):
    """The paired shift of a variant from the baseline: ``variant`` and ``baseline`` are the
    values over the same seeds (NaN where a seed has none), ``ensemble`` the baseline's
    values over its whole ensemble. Returns ``(shift, se)`` in units of the ensemble's
    standard deviation (ddof 1); NaN where it is zero or undefined, ``se`` NaN below two
    pairs."""
    v, b = np.asarray(variant, float), np.asarray(baseline, float)
    e = np.asarray(ensemble, float)
    e = e[np.isfinite(e)]
    d = (v - b)[np.isfinite(v) & np.isfinite(b)]
    s = e.std(ddof=1) if len(e) > 1 else np.nan
    if not len(d) or not np.isfinite(s) or s == 0:
        return np.nan, np.nan
    se = d.std(ddof=1) / np.sqrt(len(d)) / s if len(d) > 1 else np.nan
    return float(d.mean() / s), float(se)


def verdict(shift_, se):
    """``"matters"``, ``"small"`` (real but below :data:`MATTERS`), ``"noise"`` or ``""``
    (undefined) for a shift and its standard error."""
    if not np.isfinite(shift_):
        return ""
    if np.isfinite(se) and abs(shift_) <= SIGNIFICANT * se:
        return "noise"
    return "matters" if abs(shift_) >= MATTERS else "small"


def paired_shifts(values, names, scenes, quantities):
    """``(seeds, grids, shifts, errors)`` of runs ``values[(name, scene, seed)]`` (dicts of
    quantities; NaN or absent where a run has none): ``grids[q]`` over (name, scene, seed),
    and each name's :func:`shift` from the first name, ``shifts`` and ``errors`` over (name,
    scene, quantity), NaN for the first."""
    seeds = sorted({k[2] for k in values})
    shape = (len(names), len(scenes), len(seeds))
    grids = {q.name: np.full(shape, np.nan) for q in quantities}
    for (v, scene, seed), got in values.items():
        at = (names.index(v), scenes.index(scene), seeds.index(seed))
        for q in quantities:
            grids[q.name][at] = got.get(q.name, np.nan)
    shifts = np.full((len(names), len(scenes), len(quantities)), np.nan)
    errors = np.full_like(shifts, np.nan)
    for a in range(1, len(names)):
        for b in range(len(scenes)):
            for c, q in enumerate(quantities):
                g = grids[q.name]
                ran = np.isfinite(g[a, b])
                shifts[a, b, c], errors[a, b, c] = shift(g[a, b][ran], g[0, b][ran], g[0, b])
    return seeds, grids, shifts, errors


def sensitivity_dataset(values, variants, scenes, info):
    """The dataset over ``variant`` (``"baseline"`` first), ``scene``, ``seed`` and
    ``quantity``: ``values[(variant, scene, seed)]`` are a run's quantities (a dict, NaN or
    absent where the variant does not change them); ``variants`` maps a variant to its
    ``(kind, description)``; ``info[(variant, scene)]`` holds the runs' settling
    ``threshold`` (J), settling ``energy`` and ``friction``. Adds ``shift`` and ``shift_se``
    (:func:`shift`)."""
    names = ["baseline"] + [v for v in variants if v != "baseline"]
    seeds, grids, shifts, errors = paired_shifts(values, names, scenes, ALL_QUANTITIES)
    kinds = [variants.get(v, ("ensemble", "the scene's ensemble"))[0] for v in names]
    texts = [variants.get(v, ("ensemble", "the scene's ensemble"))[1] for v in names]
    def per(key, default=np.nan):
        return np.array([[info.get((v, s), {}).get(key, default) for s in scenes]
                         for v in names])

    data = {q.name: grids[q.name] for q in ALL_QUANTITIES}
    ds = xr.Dataset(variables("sensitivity", data))
    ds["shift"] = variable("shift", shifts, dataset="sensitivity")
    ds["shift_se"] = variable("shift_se", errors, dataset="sensitivity")
    ds["settle_threshold"] = variable("settle_threshold", per("threshold").astype(float),
                                      dataset="sensitivity")
    ds["settle_energy"] = variable("settle_energy", per("energy", "").astype(object),
                                   dataset="sensitivity")
    ds["friction"] = variable("friction", [info.get(("baseline", s), {}).get("friction", np.nan)
                                           for s in scenes], dims=("scene",))
    ds.attrs.update(significant=SIGNIFICANT, matters=MATTERS)   # what the report and figure say
    return ds.assign_coords(variables("sensitivity", {
        "variant": np.array(names, dtype=object), "scene": np.array(scenes, dtype=object),
        "seed": np.array(seeds), "quantity": np.array([q.name for q in ALL_QUANTITIES],
                                                     dtype=object),
        "variant_kind": np.array(kinds, dtype=object),
        "variant_description": np.array(texts, dtype=object)}))
