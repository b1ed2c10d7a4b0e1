"""The summary of a friction and particle-count sweep (its cases: :mod:`granular.model.sweep`;
its ``summary.nc``: :func:`granular.io.datasets.sweep_summary_dataset`).

Units: SI; stresses in Pa, negative in compression. The summary (one value per case, from
the end of each case's compaction, t = duration):

- ``shear_stress``: magnitude of the off-diagonal part of Eq. 1's symmetric tensor,
  sqrt(s12^2 + s13^2 + s23^2) (Pa)
- ``normal_anisotropy``: (max - min of s11, s22, s33)/|mean of them| (1)
- ``stress_ratio``: mean lateral over vertical normal stress of Eq. 1, (s11 + s22)/(2 s33) (1)
- ``lateral_weight_fraction``: the weight carried by the lateral walls (1)
- ``solid_fraction``: particle volume over box volume at the start of compaction (1)

The paper expects the shear stress and the anisotropy to vanish as N grows (section 3.3).
"""

import numpy as np


def summarise(compactions):
    """The summary numbers of a sweep from its cases' ``compaction.nc`` datasets, in their
    order: a dict of arrays over the cases, ``shear_stress`` (Pa), ``normal_anisotropy``,
    ``stress_ratio``, ``lateral_weight_fraction``, ``solid_fraction`` (1) and ``stress_eq1``
    (case, 3, 3) (Pa), Eq. 1's tensor at the end of compaction."""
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
    return {"shear_stress": np.asarray(rows["shear"]),
            "normal_anisotropy": np.asarray(rows["aniso"]),
            "stress_ratio": np.asarray(rows["ratio"]),
            "lateral_weight_fraction": np.asarray(rows["lateral"]),
            "solid_fraction": np.asarray(rows["solid"]),
            "stress_eq1": np.array(rows["eq1"]).reshape(-1, 3, 3)}
