"""Friction and particle-count sweeps: the cases of a sweep and their summary dataset.

Units: SI; stresses in Pa, negative in compression. A sweep varies ``contact.friction`` and
``particles.count`` over a grid (and the generator seed over a list). Particle count changes
at fixed box and total mass: by default the radii and the generation cell scale by
``(N_base/N)^(1/3)`` so the packing keeps its solid volume and its generation column keeps
its height; with ``keep_radii`` the radii (and cell) stay and the column grows.

The summary (one row per case, from the end of each case's compaction, t = duration):

- ``shear_stress``: magnitude of the off-diagonal part of Eq. 1's symmetric tensor,
  sqrt(s12^2 + s13^2 + s23^2) (Pa)
- ``normal_anisotropy``: (max - min of s11, s22, s33)/|mean of them| (1)
- ``stress_ratio``: mean lateral over vertical normal stress of Eq. 1, (s11 + s22)/(2 s33) (1)
- ``lateral_weight_fraction``: the weight carried by the lateral walls (1)
- ``solid_fraction``: particle volume over box volume at the start of compaction (1)

The paper expects the shear stress and the anisotropy to vanish as N grows (section 3.3).
"""

import numpy as np
import xarray as xr


def case_name(friction, count, seed):
    """Name of one sweep case, e.g. ``mu0.3_N4000_s1``."""
    return f"mu{friction:g}_N{count}_s{seed}"


def cases(sweep):
    """The cases of a sweep (a mapping with ``friction``, ``count``, ``seeds``): list of
    ``(name, friction, count, seed)``."""
    return [(case_name(mu, n, seed), float(mu), int(n), int(seed))
            for mu in sweep["friction"] for n in sweep["count"] for seed in sweep["seeds"]]


def case_scene(base, sweep, friction, count, seed, name):
    """The scene of one case: ``base`` (a Scene) updated with the sweep's ``scene``
    overrides, then friction, count and seed; radii and cell scaled unless ``keep_radii``."""
    scene = base.updated(sweep.get("scene") or {})
    m = scene.to_mapping()
    p = dict(m["particles"], count=int(count), seed=int(seed))
    if not sweep.get("keep_radii", False):
        scale = (scene.particles.count / count) ** (1.0 / 3.0)
        for key in ("radius_min", "radius_max", "cell_size"):
            p[key] = p[key] * scale
    return scene.updated({"name": name, "particles": p, "contact": {"friction": float(friction)}})


def summarise(compactions, friction, count, seed):
    """The summary dataset of a sweep from its cases' ``compaction.nc`` datasets."""
    rows = {k: [] for k in ("shear", "aniso", "ratio", "lateral", "solid", "eq1")}
    for ds in compactions:
        s = ds["stress_eq1"].isel(time=-1).values
        sym = 0.5 * (s + s.T)
        normal = np.diag(sym)
        rows["eq1"].append(s)
        rows["shear"].append(np.sqrt(sym[0, 1] ** 2 + sym[0, 2] ** 2 + sym[1, 2] ** 2))
        rows["aniso"].append((normal.max() - normal.min()) / abs(normal.mean()))
        rows["ratio"].append(0.5 * (normal[0] + normal[1]) / normal[2])
        rows["lateral"].append(float(ds["lateral_weight_fraction"].isel(time=-1)))
        solid = float((4.0 / 3.0 * np.pi * ds["radius"] ** 3).sum())
        rows["solid"].append(solid / float(ds["box_volume"].isel(time=0)))
    c = ("case",)
    v = lambda data, units, name: xr.Variable(c, np.asarray(data), {"units": units,   # noqa: E731
                                                                     "long_name": name})
    return xr.Dataset(
        {"shear_stress": v(rows["shear"], "Pa", "shear stress magnitude of Eq. 1"),
         "normal_anisotropy": v(rows["aniso"], "1", "normal-stress anisotropy of Eq. 1"),
         "stress_ratio": v(rows["ratio"], "1", "lateral to vertical normal stress ratio (Eq. 1)"),
         "lateral_weight_fraction": v(rows["lateral"], "1", "weight fraction on the lateral walls"),
         "solid_fraction": v(rows["solid"], "1", "solid fraction at the start of compaction"),
         "stress_eq1": xr.Variable(("case", "i", "j"), np.array(rows["eq1"]).reshape(-1, 3, 3),
                                   {"units": "Pa", "long_name": "Eq. 1 stress at the end of compaction"})},
        coords={"friction": v(friction, "1", "friction coefficient"),
                "count": v(count, "1", "particle count N"),
                "seed": v(seed, "1", "generator seed"),
                "i": ["x", "y", "z"], "j": ["x", "y", "z"]})
