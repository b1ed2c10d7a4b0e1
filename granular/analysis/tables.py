"""The paper's comparison table over ensembles of realisations: per scene and quantity the
mean, standard deviation and range over the generator seeds, beside the paper's value with
where it falls (z-score, inside or outside the range).

Units: SI in the datasets and the csv (Pa for stresses, 1 for strains, fractions and
errors); compression negative. The Markdown shows fractions in % (strain in per mille).
The quantities (:data:`granular.analysis.quantities.QUANTITIES`) come from each member's
``compaction.nc`` (:func:`quantities`), the paper's values from ``paper_reference.nc`` (made from
``workflow/data/paper_values.yaml`` by :func:`granular.io.datasets.paper_reference_dataset`);
both are collected in ``tables/stress_ensemble.nc``
(:func:`granular.io.datasets.ensemble_dataset`), from which :func:`statistics`, the csv, the
Markdown and the figure are made.
"""

import numpy as np
import pandas as pd

from .quantities import AXES, QUANTITIES

PAPER_VALUES = ("vertical_strain", "eq1_eq2_difference_max", "equilibrium_error_min",
                "equilibrium_error_max", "lateral_weight_fraction")
"""The numbers (1) the paper reports for each case besides its Eq. 1 tensor (variables of
``paper_reference.nc``)."""

QUANTITY = {q.name: q for q in QUANTITIES}
"""name -> its :class:`granular.analysis.quantities.Quantity`."""


def quantities(ds, at=1.0):
    """The quantities (:data:`granular.analysis.quantities.QUANTITIES`) of one
    ``compaction.nc`` (values at the sample nearest to ``at`` s of compaction, or over the
    compaction where the name says so), in SI units. Also ``time`` (s) of that sample,
    ``final_time`` (s) and ``identity_eq1_zz`` (Pa), the whole-box identity of the final state
    (below)."""
    snap = ds.sel(time=at, method="nearest")
    s1, s2 = snap["stress_eq1"].values, snap["stress_eq2"].values
    out = {"time": float(snap["time"])}
    for a in range(3):
        for b in range(3):
            out[f"eq1_{AXES[a]}{AXES[b]}"] = float(s1[a, b])
    for a in range(3):
        out[f"eq2_{AXES[a]}{AXES[a]}"] = float(s2[a])
    out["eq1_vs_eq2_zz"] = float((s1[2, 2] - s2[2]) / s2[2])
    eq1_normal = np.diagonal(ds["stress_eq1"].values, axis1=1, axis2=2)
    out["eq1_vs_eq2_max"] = float(np.abs((eq1_normal - ds["stress_eq2"].values)
                                         / ds["stress_eq2"].values)[1:].max())
    # the whole-box identity at the final state (docs/formulas.md, "Averaging identities"):
    # Eq. 1's sigma_33 is -(T + W z_bar/H)/A, Eq. 2's -(T + R_bottom)/(2A); for frictionless
    # walls their difference is set by the centre of mass's offset from mid-height
    end = ds.isel(time=-1)
    w = float(ds["weight"])
    floor = float(ds["wall_position"].sel(wall="z_min"))
    height = float(end["top_wall_z"]) - floor
    m = ds["mass"].values
    zbar = float((m * ds["position"].values[:, 2]).sum() / m.sum()) - floor
    area = float(ds["box_volume"].isel(time=-1)) / height
    top = float(end["wall_force"].sel(wall="z_max", i="z"))
    out["final_time"] = float(end["time"])
    out["identity_eq1_zz"] = -(top + w * zbar / height) / area
    out["com_prediction"] = w * (0.5 - zbar / height) / area
    out["gap_zz"] = float(end["stress_eq1"].sel(i="z", j="z") - end["stress_eq2"].sel(i="z"))
    out["vertical_strain"] = float(snap["vertical_strain"])
    out["lateral_weight_fraction"] = float(snap["lateral_weight_fraction"])
    out["equilibrium_error"] = float(snap["equilibrium_error"])
    out["equilibrium_error_min"] = float(ds["equilibrium_error"][1:].min())
    out["equilibrium_error_max"] = float(ds["equilibrium_error"][1:].max())
    solid = float((4.0 / 3.0 * np.pi * ds["radius"] ** 3).sum())
    out["solid_fraction"] = solid / float(ds["box_volume"].isel(time=0))
    return out


def paper_value(reference, case, quantity):
    """The paper's value (SI) of ``quantity`` (a name of the quantities) for ``case`` of
    ``paper_reference.nc``; NaN where the paper gives none (or ``case`` is None)."""
    where = QUANTITY[quantity].paper
    if case is None or where is None:
        return np.nan
    p = reference.sel(case=case)
    if where[0] == "stress_eq1":
        return float(p["stress_eq1"].sel(i=where[1], j=where[2]))
    return float(p[where[0]])


def summary(values, paper=np.nan):
    """Statistics of one quantity over an ensemble (``values``: the members' values, NaN
    left out) beside the paper's value: ``n``, ``mean``, ``std`` (sample, ddof 1), ``min``,
    ``max``, ``paper``, ``z`` ((paper - mean)/std) and ``inside`` (min <= paper <= max; None
    without a paper value)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = len(v)
    mean = float(v.mean()) if n else np.nan
    std = float(v.std(ddof=1)) if n > 1 else np.nan
    lo, hi = (float(v.min()), float(v.max())) if n else (np.nan, np.nan)
    has = np.isfinite(paper)
    z = (paper - mean) / std if has and np.isfinite(std) and std > 0 else np.nan
    return {"n": n, "mean": mean, "std": std, "min": lo, "max": hi, "paper": float(paper),
            "z": float(z), "inside": bool(lo <= paper <= hi) if has and n else None}


def statistics(ensemble):
    """The table of ``tables/stress_ensemble.nc``: one row per scene and quantity, with the
    scene, its ``reference`` case, the quantity's name, symbol and SI units and the
    :func:`summary` over the scene's seeds (a pandas DataFrame, SI units)."""
    rows = []
    for scene in ensemble["scene"].values.astype(str):
        ref = str(ensemble["reference"].sel(scene=scene).values)
        for q in QUANTITIES:
            values = ensemble[q.name].sel(scene=scene).values
            paper = float(ensemble[f"paper_{q.name}"].sel(scene=scene))
            rows.append({"scene": scene, "reference": ref, "quantity": q.name,
                         "symbol": q.symbol, "units": q.units, **summary(values, paper)})
    return pd.DataFrame(rows)


def display(x, q):
    """``x`` (SI) of quantity ``q`` in its display unit, to about three figures."""
    if not np.isfinite(x):
        return "–"
    x = x * q.scale
    digits = 1 if abs(x) >= 10 else (2 if abs(x) >= 1 else 3)
    return f"{x:.{digits}f}"


def markdown(table):
    """The Markdown of :func:`statistics`: a table per scene, quantities in display units."""
    lines = ["# Stress tensors at t = 1 s of compaction: ensembles against the paper", "",
             "Mean ± standard deviation and range over each scene's generator seeds; the "
             "paper's value, its z-score (paper − mean)/std and whether it lies inside the "
             "ensemble's range. Compression negative. '–': the paper gives no value.", ""]
    for scene, rows in table.groupby("scene", sort=False):
        n = int(rows["n"].max())
        ref = rows["reference"].iloc[0]
        lines += [f"## {scene}: {n} seeds" + (f", against the paper's {ref}" if ref else ""),
                  "", "| quantity | unit | mean ± std | min – max | paper | z | in range |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for _, r in rows.iterrows():
            q = QUANTITY[r["quantity"]]
            inside = {True: "yes", False: "**no**"}.get(r["inside"], "–")
            z = f"{r['z']:+.1f}" if np.isfinite(r["z"]) else "–"
            symbol = q.symbol.replace("|", "\\|")          # a cell's own bars
            lines.append(f"| {symbol} | {q.unit or '1'} | {display(r['mean'], q)} ± "
                         f"{display(r['std'], q)} | {display(r['min'], q)} – "
                         f"{display(r['max'], q)} | {display(r['paper'], q)} | {z} | "
                         f"{inside} |")
        lines.append("")
    return "\n".join(lines)
