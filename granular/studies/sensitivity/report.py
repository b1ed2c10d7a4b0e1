"""The sensitivity study's Markdown, from its dataset only."""

import numpy as np

from ...analysis.tables import display, summary
from .summary import ALL_QUANTITIES, MATTERS, SIGNIFICANT, verdict


def _cell(shift, se):
    if not np.isfinite(shift):
        return "–"
    text = f"{shift:+.1f}" + (f" ± {se:.1f}" if np.isfinite(se) else "")
    return f"**{text}**" if verdict(shift, se) == "matters" else text


def _lateral_share(ds, scene):
    """Lines of the lateral-wall share against the settling threshold for ``scene``."""
    q = next(q for q in ALL_QUANTITIES if q.name == "lateral_weight_fraction")
    lines = [f"### {scene}: the lateral walls' share of the weight against the settling "
             f"threshold", "", "| variant | threshold (J) | energy judged | share (%): "
             "mean ± std | min – max | runs |", "| --- | --- | --- | --- | --- | --- |"]
    for v in ds["variant"].values.astype(str):
        kind = str(ds["variant_kind"].sel(variant=v).values)
        if kind not in ("ensemble", "scene: settle"):
            continue
        s = summary(ds[q.name].sel(variant=v, scene=scene).values)
        if not s["n"]:
            continue
        t = float(ds["settle_threshold"].sel(variant=v, scene=scene))
        e = str(ds["settle_energy"].sel(variant=v, scene=scene).values)
        lines.append(f"| {v} | {t:.2g} | {e} | {display(s['mean'], q)} ± "
                     f"{display(s['std'], q)} | {display(s['min'], q)} – "
                     f"{display(s['max'], q)} | {s['n']} |")
    return lines + [""]


def markdown(ds):
    """The study's report: per scene, every quantity's shift under each variant (in units of
    the ensemble's standard deviation, ± its standard error; bold where it matters), then
    what each variant moves, and the lateral walls' share against the settling threshold for
    the frictional scenes."""
    variants = [v for v in ds["variant"].values.astype(str) if v != "baseline"]
    lines = [
        "# Sensitivity of the table to what the paper leaves open", "",
        "Each variant runs on the first seeds of each scene's ensemble; a cell is the mean "
        "change from the baseline over the same seeds, in standard deviations of the "
        "baseline's whole ensemble, ± its standard error. Bold: it matters (at least "
        f"{MATTERS:g} standard deviation and beyond {SIGNIFICANT:g} standard errors); within "
        f"{SIGNIFICANT:g} standard errors of zero it is noise. '–': the variant does not "
        "change that quantity, or the ensemble has no spread in it.", "",
        "Variants:", ""]
    lines += [f"- `{v}` ({ds['variant_kind'].sel(variant=v).values}): "
              f"{ds['variant_description'].sel(variant=v).values}" for v in variants]
    lines.append("")
    for scene in ds["scene"].values.astype(str):
        n = int(np.isfinite(ds["eq1_zz"].sel(variant="baseline", scene=scene)).sum())
        lines += [f"## {scene} (ensemble of {n} seeds)", "",
                  "| quantity | ensemble: mean ± std | " + " | ".join(variants) + " |",
                  "| --- | --- | " + " | ".join("---" for _ in variants) + " |"]
        moved = {v: [] for v in variants}
        for q in ALL_QUANTITIES:
            base = summary(ds[q.name].sel(variant="baseline", scene=scene).values)
            cells = []
            for v in variants:
                sh = float(ds["shift"].sel(variant=v, scene=scene, quantity=q.name))
                se = float(ds["shift_se"].sel(variant=v, scene=scene, quantity=q.name))
                cells.append(_cell(sh, se))
                if verdict(sh, se) == "matters":
                    moved[v].append(f"{q.symbol} ({sh:+.1f})")
            unit = f" {q.unit}" if q.unit else ""
            symbol = q.symbol.replace("|", "\\|")
            lines.append(f"| {symbol} | {display(base['mean'], q)} ± "
                         f"{display(base['std'], q)}{unit} | "
                         + " | ".join(cells) + " |")
        lines += ["", "What matters:", ""]
        lines += [f"- `{v}`: " + (", ".join(m) if m else "nothing beyond the packing noise")
                  for v, m in moved.items()]
        lines.append("")
        if float(ds["friction"].sel(scene=scene)) > 0:
            lines += _lateral_share(ds, scene)
    return "\n".join(lines)
