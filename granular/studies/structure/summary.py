"""The structure study's dataset: each member's structure (the scalars of
:func:`granular.analysis.structure.measure`, the lateral walls' layering and density
profiles) and its Eq. 1 stresses at the table's time, over ``scene`` and ``seed``; and the
statistics that say whether a scene's sigma_11 has two modes and what separates them.

Units: stresses Pa (compression negative), distances m, everything else 1.
"""

import numpy as np
import xarray as xr

from ...analysis.modes import split
from ...io.datasets import STRUCTURE_SCALARS, STRUCTURE_WALLS
from ...io.variables import variable, variables

STRESSES = ("eq1_xx", "eq1_yy", "eq1_zz")
"""The table's stresses (Pa) beside each member's structure."""

BANDS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
"""Edges (m) of the bands of contact height of the lateral walls' pressure."""

MEASURES = ("q6_global", "q6_interior", "crystal_fraction", "crystal_fraction_interior",
            "z_pairs", "z_walls", "coverage", "second_peak", "solid_fraction")
"""What the report and the figure set against the stresses (the wall scalars averaged over
the four lateral walls)."""


def disjoint(values, mode):
    """Whether the ranges of ``values`` in the two modes of
    :func:`granular.analysis.modes.split` do not overlap."""
    v, m = np.asarray(values, float), np.asarray(mode, float)
    a, b = v[(m == 0) & np.isfinite(v)], v[(m == 1) & np.isfinite(v)]
    return bool(len(a) and len(b) and (a.max() < b.min() or b.max() < a.min()))


def separation(values, mode):
    """``(mean of mode 0, mean of mode 1, difference over the pooled standard deviation)`` of
    ``values`` between the two modes of :func:`~granular.analysis.modes.split` (NaN where a
    mode has no value, or the pooled deviation is zero or undefined)."""
    v, m = np.asarray(values, float), np.asarray(mode, float)
    a, b = v[(m == 0) & np.isfinite(v)], v[(m == 1) & np.isfinite(v)]
    if not len(a) or not len(b):
        return np.nan, np.nan, np.nan
    dof = len(a) + len(b) - 2
    ss = ((a - a.mean()) ** 2).sum() + ((b - b.mean()) ** 2).sum()
    pooled = np.sqrt(ss / dof) if dof > 0 else np.nan
    d = (b.mean() - a.mean()) / pooled if pooled and np.isfinite(pooled) else np.nan
    return float(a.mean()), float(b.mean()), float(d)


def correlation(x, y):
    """Pearson's r (1) of the finite pairs of ``x`` and ``y``; NaN below three or with no
    spread."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or x[ok].std() == 0 or y[ok].std() == 0:
        return np.nan
    return float(np.corrcoef(x[ok], y[ok])[0, 1])


def study_dataset(members, scenes):
    """The dataset over ``scene``, ``seed``, ``lateral_wall`` and ``wall_distance``:
    ``members[(scene, seed)]`` is ``(measured, stresses)``, ``measured`` a packing's
    :func:`granular.analysis.structure.measure` (the same profile bins for every member) and
    ``stresses`` its table quantities (at least :data:`STRESSES` and ``solid_fraction``) and
    ``lateral_pressure``, the lateral walls' pressure in the :data:`BANDS` (Pa,
    :func:`granular.analysis.stress.lateral_wall_pressure`).
    The wall scalars (``coverage``, ``second_peak`` ...) are kept per ``lateral_wall``; adds
    ``mode``, each scene's :func:`~granular.analysis.modes.split` of sigma_11, and the
    measurement's settings as attributes ``structure_<setting>``."""
    seeds = sorted({s for _, s in members})
    first = next(iter(members.values()))[0]
    walls = list(first["walls_measured"])
    h = first["wall_distance"]
    shape = (len(scenes), len(seeds))
    grid = {k: np.full(shape, np.nan) for k in STRUCTURE_SCALARS + STRESSES
            + ("solid_fraction", "neighbour_cutoff", "mean_diameter")}
    wall = {k: np.full(shape + (len(walls),), np.nan) for k in STRUCTURE_WALLS}
    profile = np.full(shape + (len(walls), len(h)), np.nan)
    pressure = np.full(shape + (len(BANDS) - 1,), np.nan)
    for (scene, seed), (m, q) in members.items():
        a, b = scenes.index(scene), seeds.index(seed)
        for k in STRUCTURE_SCALARS:
            grid[k][a, b] = m[k]
        grid["neighbour_cutoff"][a, b] = m["cutoff"]
        grid["mean_diameter"][a, b] = m["mean_diameter"]
        for k in STRESSES + ("solid_fraction",):
            grid[k][a, b] = q[k]
        for k in STRUCTURE_WALLS:
            wall[k][a, b] = m[k]
        profile[a, b] = m["profile"]
        pressure[a, b] = q["lateral_pressure"]
    mode = np.stack([split(grid["eq1_xx"][a])[0] for a in range(len(scenes))])
    dims = ("scene", "seed")
    data = {k: variable(k, v, dims=dims, dataset="structure") for k, v in grid.items()}
    data.update({k: variable(k, v, dims=dims + ("lateral_wall",), dataset="structure")
                 for k, v in wall.items()})
    data["density_profile"] = variable("density_profile", profile,
                                       dims=dims + ("lateral_wall", "wall_distance"),
                                       dataset="structure")
    data["mode"] = variable("mode", mode, dataset="structure")
    data["lateral_pressure"] = variable("lateral_pressure", pressure, dataset="structure")
    ds = xr.Dataset(data, coords=variables("structure", {
        "scene": np.array(scenes, dtype=object), "seed": np.array(seeds),
        "lateral_wall": np.array(walls, dtype=object), "wall_distance": h,
        "height_band": np.array(BANDS[:-1])}))
    ds.attrs.update({f"structure_{k}": v for k, v in first["settings"].items()
                     if k != "cutoff"})
    return ds


def measure_values(ds, scene, name, band=None):
    """The values over ``seed`` of ``name`` (a variable of the dataset, the wall scalars
    averaged over the lateral walls; ``band`` the index of a height band) for ``scene``."""
    v = ds[name].sel(scene=scene)
    if band is not None:
        v = v.isel(height_band=band)
    return (v.mean("lateral_wall") if "lateral_wall" in v.dims else v).values
