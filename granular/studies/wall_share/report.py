"""The wall-share study's Markdown, from its dataset only."""

import numpy as np

from ...analysis.tables import QUANTITY, display, summary
from ..sensitivity.summary import verdict
from .summary import REFERENCE

SHOWN = ("lateral_weight_fraction", "eq1_xx", "eq1_yy", "eq1_zz", "eq2_zz", "vertical_strain")
"""The quantities the study reports: the share, the Eq. 1 stresses, Eq. 2's sigma_33, the
strain."""

SHARE = "lateral_weight_fraction"


def _cell(ds, v, scene, name):
    q = QUANTITY[name]
    s = summary(ds[name].sel(tangential=v, scene=scene).values)
    if not s["n"]:
        return "–"
    text = f"{display(s['mean'], q)} ± {display(s['std'], q)}"
    if v == REFERENCE:
        return text
    k = list(ds["quantity"].values.astype(str)).index(name)
    d = float(ds["difference"].sel(tangential=v, scene=scene).values[k])
    se = float(ds["difference_se"].sel(tangential=v, scene=scene).values[k])
    shift = f"{d:+.1f}σ" if np.isfinite(d) else ""
    return f"{text} ({'**' + shift + '**' if verdict(d, se) == 'matters' else shift})"


def _reaches(ds, v, scene, paper):
    """Whether the paper's share lies within the variant's members' range, or how many of its
    standard deviations away its mean is."""
    s = summary(ds[SHARE].sel(tangential=v, scene=scene).values, paper)
    if s["inside"]:
        return f"{v} (inside its members' range)"
    return None if not np.isfinite(s["z"]) or abs(s["z"]) > 2 else f"{v} (z = {s['z']:+.1f})"


def markdown(ds):
    """Per scene, each variant's mean ± std of the :data:`SHOWN` quantities with its paired
    difference from :data:`~granular.studies.wall_share.summary.REFERENCE` in that ensemble's
    standard deviations (bold where it matters), the paper's values, which variants' share
    reaches the paper's, and each variant's law."""
    variants = list(ds["tangential"].values.astype(str))
    heads = [QUANTITY[n] for n in SHOWN]
    lines = ["# What sets the lateral walls' share of the weight", "",
             "Each variant of the tangential law (contact.tangential, docs/physics.md, "
             "\"Tangential law variants\") runs the first seeds of the scene's ensemble from the "
             "same generated grids; granular is the scene's own members. Mean ± standard "
             "deviation over the members, and in brackets the mean paired difference from "
             "granular in standard deviations of its members (bold where it matters: at least "
             f"{float(ds.attrs['matters']):g} standard deviation, beyond "
             f"{float(ds.attrs['significant']):g} standard errors). Compression negative.", ""]
    for scene in ds["scene"].values.astype(str):
        lines += [f"## {scene}", "",
                  "| variant | " + " | ".join(f"{q.symbol} ({q.unit})" if q.unit else q.symbol
                                              for q in heads) + " |",
                  "| --- |" + " --- |" * len(heads)]
        for v in variants:
            lines.append(f"| {v} | " + " | ".join(_cell(ds, v, scene, n) for n in SHOWN)
                         + " |")
        paper = {n: float(ds[f"paper_{n}"].sel(scene=scene)) for n in SHOWN}
        lines.append("| paper | " + " | ".join(display(paper[n], QUANTITY[n]) for n in SHOWN)
                     + " |")
        share = paper[SHARE]
        n = int(np.isfinite(ds[SHARE].sel(scene=scene).values).sum(axis=-1).min())
        lines += ["", f"{n} members per variant."]
        if np.isfinite(share):
            reach = [r for v in variants if (r := _reaches(ds, v, scene, share))]
            means = {v: summary(ds[SHARE].sel(tangential=v, scene=scene).values)["mean"]
                     for v in variants}
            lo, hi = min(means, key=means.get), max(means, key=means.get)
            q = QUANTITY[SHARE]
            lines += ["", f"The paper's share, {display(share, q)} {q.unit}, is reached by: "
                      + (", ".join(reach) if reach else "no variant (none has it within two "
                         "standard deviations of its mean)") + ". The variants' mean shares run "
                      f"from {display(means[lo], q)} {q.unit} ({lo}) to "
                      f"{display(means[hi], q)} {q.unit} ({hi})."]
        lines.append("")
    lines += ["## The variants' laws", ""]
    lines += [f"- {v}: {law}" for v, law in zip(variants, ds["tangential_law"].values.astype(str))]
    return "\n".join(lines) + "\n"
