"""The engines study's Markdown, from its dataset only."""

import numpy as np

from ...analysis.quantities import QUANTITIES
from ...analysis.tables import display, summary
from ..sensitivity.summary import verdict
from .summary import REFERENCE


def _cell(d, se):
    if not np.isfinite(d):
        return "–"
    text = f"{d:+.1f}" + (f" ± {se:.1f}" if np.isfinite(se) else "")
    return f"**{text}**" if verdict(d, se) == "matters" else text


def markdown(ds):
    """Per scene, each quantity's mean ± std per engine and each other engine's paired
    difference from :data:`~granular.studies.engines.summary.REFERENCE` in its ensemble's
    standard deviations (± standard error; bold where it matters, 'noise' within two standard
    errors), then how each engine ran."""
    engines = list(ds["engine"].values.astype(str))
    others = [e for e in engines if e != REFERENCE]
    lines = ["# The paper's scenes on both engines", "",
             "Every engine runs the first seeds of each table scene from the same generated "
             "grids, with velocity Verlet at the same dt. A difference is the mean over the "
             "seeds of (other engine - this project's), in standard deviations of this "
             "project's members, ± its standard error; bold where it matters (at least "
             f"{float(ds.attrs['matters']):g} standard deviation, beyond "
             f"{float(ds.attrs['significant']):g} standard errors). docs/lammps.md states "
             "what of the law LAMMPS says differently.", ""]
    for scene in ds["scene"].values.astype(str):
        head = " | ".join(f"{e}: mean ± std" for e in engines)
        diffs = " | ".join(f"{e} − {REFERENCE} (σ)" for e in others)
        lines += [f"## {scene}", "", f"| quantity | {head} | {diffs} | verdict |",
                  "| --- |" + " --- |" * (len(engines) + len(others) + 1)]
        for k, q in enumerate(QUANTITIES):
            cells = []
            for e in engines:
                s = summary(ds[q.name].sel(engine=e, scene=scene).values)
                cells.append(f"{display(s['mean'], q)} ± {display(s['std'], q)} {q.unit}"
                             .strip() if s["n"] else "–")
            d = [ds["difference"].sel(engine=e, scene=scene).values[k] for e in others]
            se = [ds["difference_se"].sel(engine=e, scene=scene).values[k] for e in others]
            words = ", ".join(filter(None, (verdict(a, b) for a, b in zip(d, se))))
            lines.append(f"| {q.symbol} | " + " | ".join(cells) + " | "
                         + " | ".join(_cell(a, b) for a, b in zip(d, se)) + f" | {words} |")
        n = int(np.isfinite(ds["eq1_zz"].sel(scene=scene).values).sum(axis=-1).min())
        lines += ["", f"{n} members per engine.", ""]
    lines += ["## How each engine ran", ""]
    lines += [f"- {e}: {r}" for e, r in zip(engines, ds["engine_run"].values.astype(str))]
    return "\n".join(lines) + "\n"
