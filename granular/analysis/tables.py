"""The paper's comparison table: stress tensors at t = 1 s beside the paper's, Eq. 1 against
Eq. 2, equilibrium errors, strains and the weight on the lateral walls.

Units: Pa for stresses, fractions (1) for strains and errors; compression negative. Every
number comes from a dataset: the scenes' ``compaction.nc`` and ``paper_reference.nc`` (made
from ``workflow/data/paper_values.yaml`` by
:func:`granular.io.datasets.paper_reference_dataset`).
"""

import numpy as np
import pandas as pd

AXES = "xyz"

PAPER_VALUES = ("vertical_strain", "eq1_eq2_difference_max", "equilibrium_error_min",
                "equilibrium_error_max", "lateral_weight_fraction")
"""The numbers (1) the paper reports for each case besides its Eq. 1 tensor (variables of
``paper_reference.nc``)."""


def stress_table(compactions, reference, at=1.0):
    """One row per scene: ``compactions`` maps scene name -> (compaction dataset, reference
    case name or None). Returns a pandas DataFrame."""
    rows = []
    for scene, (ds, ref) in compactions.items():
        snap = ds.sel(time=at, method="nearest")
        s1, s2 = snap["stress_eq1"].values, snap["stress_eq2"].values
        row = {"scene": scene, "time_s": float(snap["time"])}
        for a in range(3):
            for b in range(3):
                row[f"eq1_{AXES[a]}{AXES[b]}_Pa"] = s1[a, b]
        for a in range(3):
            row[f"eq2_{AXES[a]}{AXES[a]}_Pa"] = s2[a]
            row[f"eq1_vs_eq2_{AXES[a]}{AXES[a]}"] = (s1[a, a] - s2[a]) / s2[a]
        row["eq1_vs_eq2_max_over_time"] = float(np.abs(
            (np.diagonal(ds["stress_eq1"].values, axis1=1, axis2=2) - ds["stress_eq2"].values)
            / ds["stress_eq2"].values)[1:].max())
        row["equilibrium_error"] = float(snap["equilibrium_error"])
        row["equilibrium_error_min"] = float(ds["equilibrium_error"][1:].min())
        row["equilibrium_error_max"] = float(ds["equilibrium_error"][1:].max())
        # the whole-box identity at the final state (docs/formulas.md, "Averaging identities"): Eq. 1's sigma_33 is
        # -(T + W z_bar/H)/A, Eq. 2's -(T + R_bottom)/(2A); for frictionless walls their
        # difference is set by the centre of mass's offset from mid-height, W (1/2 - z_bar/H)/A
        end = ds.isel(time=-1)
        w = float(ds["weight"])
        floor = float(ds["wall_position"].sel(wall="z_min"))
        height = float(end["top_wall_z"]) - floor
        m = ds["mass"].values
        zbar = float((m * ds["position"].values[:, 2]).sum() / m.sum()) - floor
        area = float(ds["box_volume"].isel(time=-1)) / height
        top = float(end["wall_force"].sel(wall="z_max", i="z"))
        row["final_time_s"] = float(end["time"])
        row["identity_eq1_zz_Pa"] = -(top + w * zbar / height) / area
        row["com_offset_Pa"] = w * (0.5 - zbar / height) / area
        row["eq1_minus_eq2_zz_final_Pa"] = float(end["stress_eq1"].sel(i="z", j="z")
                                                 - end["stress_eq2"].sel(i="z"))
        row["vertical_strain"] = float(snap["vertical_strain"])
        row["lateral_weight_fraction"] = float(snap["lateral_weight_fraction"])
        if ref is not None:
            p = reference.sel(case=ref)
            ps = p["stress_eq1"].values
            for a in range(3):
                for b in range(3):
                    row[f"paper_eq1_{AXES[a]}{AXES[b]}_Pa"] = ps[a, b]
            for key in PAPER_VALUES:
                row[f"paper_{key}"] = float(p[key])
        rows.append(row)
    return pd.DataFrame(rows)


def _tensor(t):
    return "<br>".join(" ".join(f"{t[a, b]:9.1f}" for b in range(3)) for a in range(3))


def markdown(table):
    """A readable Markdown rendering of :func:`stress_table`."""
    lines = ["| scene | Eq. 1 at t = 1 s (Pa) | paper, Eq. 1 (Pa) | Eq. 2 normal (Pa) | "
             "Eq. 1 vs Eq. 2 (σ11, σ22, σ33) | max over time (paper) | σ33: Eq. 1 − Eq. 2, "
             "and its centre-of-mass prediction W(½ − z̄/H)/A (Pa) | equilibrium error "
             "t = 1 s [range] (paper) | strain ‰ (paper) | lateral weight (paper) |",
             "|" + "---|" * 10]
    for _, r in table.iterrows():
        t = np.array([[r[f"eq1_{a}{b}_Pa"] for b in AXES] for a in AXES])
        has = "paper_eq1_xx_Pa" in r and not np.isnan(r.get("paper_eq1_xx_Pa", np.nan))
        p = (_tensor(np.array([[r[f"paper_eq1_{a}{b}_Pa"] for b in AXES] for a in AXES]))
             if has else "–")
        pv = (lambda k, f: f(r[f"paper_{k}"]) if has and np.isfinite(r[f"paper_{k}"])   # noqa: E731
              else "–")
        pct = lambda x: f"{100 * x:.1f} %"   # noqa: E731
        lines.append(
            f"| {r['scene']} | {_tensor(t)} | {p} | "
            + " ".join(f"{r[f'eq2_{a}{a}_Pa']:.1f}" for a in AXES) + " | "
            + ", ".join(pct(r[f"eq1_vs_eq2_{a}{a}"]) for a in AXES) + " | "
            + f"{pct(r['eq1_vs_eq2_max_over_time'])} ({pv('eq1_eq2_difference_max', pct)}) | "
            + f"{r['eq1_minus_eq2_zz_final_Pa']:.1f}, {r['com_offset_Pa']:.1f} | "
            + f"{pct(r['equilibrium_error'])} [{pct(r['equilibrium_error_min'])}–"
            + f"{pct(r['equilibrium_error_max'])}] ({pv('equilibrium_error_min', pct)}–"
            + f"{pv('equilibrium_error_max', pct)}) | "
            + f"{1000 * r['vertical_strain']:.2f} ({pv('vertical_strain', lambda x: f'{1000 * x:.1f}')}) | "
            + f"{pct(r['lateral_weight_fraction'])} ({pv('lateral_weight_fraction', pct)}) |")
    return "\n".join(lines) + "\n"
