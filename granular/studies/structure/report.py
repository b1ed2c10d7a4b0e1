"""The structure study's Markdown, from its dataset only."""

import numpy as np

from ...analysis.modes import DRAWS, gap_p_value, split
from . import summary as S
from .summary import MEASURES, STRESSES, measure_values

LABELS = {
    "eq1_xx": "σ11 (Pa)", "eq1_yy": "σ22 (Pa)", "eq1_zz": "σ33 (Pa)",
    "q6_global": "Q6", "q6_interior": "Q6 interior", "crystal_fraction": "crystal",
    "crystal_fraction_interior": "crystal interior", "z_pairs": "Z", "z_walls": "Z + walls",
    "coverage": "wall coverage", "second_peak": "2nd layer peak",
    "solid_fraction": "solid fraction",
}
"""Column heads of the quantities."""


def _f(v, name):
    if not np.isfinite(v):
        return "–"
    return f"{v:.1f}" if name in STRESSES else f"{v:.3f}"


def _members(ds, scene):
    names = STRESSES + MEASURES
    lines = ["| seed | " + " | ".join(LABELS[n] for n in names) + " | σ11 mode |",
             "| --- |" + " --- |" * (len(names) + 1)]
    values = {n: measure_values(ds, scene, n) for n in names}
    mode = ds["mode"].sel(scene=scene).values
    for k, seed in enumerate(ds["seed"].values):
        if not np.isfinite(values["eq1_xx"][k]):
            continue
        tag = {0.0: "less compressive", 1.0: "more compressive"}.get(float(mode[k]), "–")
        lines.append(f"| {seed} | " + " | ".join(_f(values[n][k], n) for n in names)
                     + f" | {tag} |")
    return lines


def _modes(ds, scene):
    mode = ds["mode"].sel(scene=scene).values
    lines = []
    for name in ("eq1_xx", "eq1_yy"):
        m, gap = split(measure_values(ds, scene, name))
        n = int(np.isfinite(m).sum())
        n1 = int(np.nansum(m))
        p = gap_p_value(gap, n, DRAWS)
        chance = f"< {1 / DRAWS:.0g}" if p == 0 else f"{p:.2g}"
        lines.append(f"- {LABELS[name]}: best split {n - n1} + {n1} members (seeds "
                     f"{', '.join(str(s) for s in ds['seed'].values[m == 1])} the more "
                     f"compressive), gap between the groups {gap:.1f} pooled within-group "
                     f"standard deviations; {n} values drawn from one Gaussian give a gap as "
                     f"large with probability {chance}.")
    lines += ["", "Between the two modes of σ11 (mode 0 the less compressive): each measure's "
              "mean per mode, their difference in pooled standard deviations (d), whether "
              "the modes' ranges are disjoint, and Pearson's r of σ11 and of σ22 with the "
              "measure over the members. The lateral walls' pressure by height of the contact "
              "points is that of the table's state (compression positive).", "",
              "| measure | mode 0 | mode 1 | d | disjoint | r with σ11 | r with σ22 |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    sxx, syy = measure_values(ds, scene, "eq1_xx"), measure_values(ds, scene, "eq1_yy")
    rows = [(LABELS[n], n, None) for n in ("eq1_yy", "eq1_zz") + MEASURES]
    edges = list(ds["height_band"].values) + [S.BANDS[-1]]
    rows += [(f"wall pressure, z {lo:g}-{hi:g} m (Pa)", "lateral_pressure", k)
             for k, (lo, hi) in enumerate(zip(edges[:-1], edges[1:]))]
    for label, name, band in rows:
        v = measure_values(ds, scene, name, band)
        a, b, d = S.separation(v, mode)
        shown = "eq1_xx" if band is not None else name
        lines.append(f"| {label} | {_f(a, shown)} | {_f(b, shown)} | {d:+.1f} | "
                     f"{'yes' if S.disjoint(v, mode) else 'no'} | {S.correlation(v, sxx):+.2f} | "
                     f"{S.correlation(v, syy):+.2f} |")
    return lines


def markdown(ds):
    """Per scene, each member's stresses and structure, the best split of σ11 and σ22 in two
    and, between σ11's modes, what each structural measure does; then the settings."""
    a = ds.attrs
    lines = ["# The structure of the table's packings", "",
             "Each member's settled packing: Steinhardt's Q6 over every bond and over the "
             "interior particles' bonds (two mean diameters or more from the walls, floor and "
             "top), the fraction of crystal-like particles (ten Wolde et al. 1996), the "
             "coordination from overlaps (particle pairs; walls added), the lateral walls' "
             "contact-layer coverage and second-layer peak of n(h)/n̄ (both averaged over the "
             "four walls) and the solid fraction; beside them the Eq. 1 stresses at the "
             "table's time. Compression negative.", ""]
    for scene in ds["scene"].values.astype(str):
        lines += [f"## {scene}", ""] + _members(ds, scene) + [""] + _modes(ds, scene) + [""]
    cutoff = ds["neighbour_cutoff"].values
    lines += ["## Settings", "",
              f"- neighbours of q6: rule '{a.get('structure_rule')}'"
              + (f", within {np.nanmean(cutoff):.4f} m" if np.isfinite(cutoff).any() else ""),
              f"- a bond crystal-like above d6 = {a.get('structure_threshold')}, a particle "
              f"with at least {a.get('structure_min_bonds')} such bonds",
              f"- rattlers: fewer than {a.get('structure_min_contacts')} contacts, walls "
              "counted, removed until none is left", ""]
    return "\n".join(lines) + "\n"
