"""The box fit's Markdown, from its dataset only."""

import numpy as np

from ...analysis.tables import QUANTITY, display, summary
from .summary import EXPECTED_AREA_ELASTICITY


def _value(x, q, unit=True):
    text = display(x, q)
    return f"{text} {q.unit}" if unit and q.unit and text != "–" else text


def _pm(x, se, q):
    return f"{display(x, q)} ± {display(se, q)}"


def _grid(ds):
    scenes = list(ds["scene"].values.astype(str))
    q = QUANTITY["solid_fraction"]
    lines = ["## The boxes run", "",
             "| box | Lx × Ly (m) | area (m²) | aspect Lx/Ly | " +
             " | ".join(f"{s}: members, solid fraction" for s in scenes) + " |",
             "| --- | --- | --- | --- |" + " --- |" * len(scenes)]
    for b in ds["box"].values.astype(str):
        one = ds.sel(box=b)
        cells = []
        for s in scenes:
            got = summary(one["solid_fraction"].sel(scene=s).values)
            cells.append(f"{got['n']}, {display(got['mean'], q)}")
        mark = " (today's)" if int(one["box_today"]) else ""
        lines.append(f"| {b}{mark} | {float(one['box_lx']):.3f} × {float(one['box_ly']):.3f} "
                     f"| {float(one['box_area']):.4f} | {float(one['box_aspect']):.3f} | "
                     + " | ".join(cells) + " |")
    return lines + [""]


def _models(ds):
    lines = ["## The models", "",
             "Each observable's members over every box, least squares in x = ln(A/A₀) and "
             "y = ln(a/a₀) about today's box: the mean at today's box, the change per unit of "
             "x and of y (± standard error), d ln|q|/d ln A (at a fixed solid fraction: +1 "
             "for the strain, −1 for σ33), s (one packing's spread about the model) and the "
             "boxes' means about the model (χ² in their standard errors / degrees of "
             "freedom).", "",
             "| observable | at today's box | per ln A | per ln a | d ln\\|q\\|/d ln A "
             "(expected) | s | lack of fit χ²/dof |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for k, o in enumerate(ds["observable"].values.astype(str)):
        q = QUANTITY[str(ds["observable_quantity"].values[k])]
        b = ds["coefficient_value"].values[k]
        se = np.sqrt(np.diagonal(ds["coefficient_cov"].values[k]))
        el = b[1] / b[0] if b[0] else np.nan
        el_se = se[1] / abs(b[0]) if b[0] else np.nan
        expected = EXPECTED_AREA_ELASTICITY.get(q.name)
        exp = f" ({expected:+g})" if expected is not None else ""
        lof, dof = float(ds["lack_of_fit"].values[k]), int(ds["lack_of_fit_dof"].values[k])
        lof_text = f"{lof:.1f}/{dof}" if dof > 0 else "–"
        lines.append(f"| {o} | {_pm(b[0], se[0], q)} | {_pm(b[1], se[1], q)} | "
                     f"{_pm(b[2], se[2], q)} | {el:+.2f} ± {el_se:.2f}{exp} | "
                     f"{display(float(ds['member_spread'].values[k]), q)} | {lof_text} |")
    units = sorted({f"{q.unit}" for q in (QUANTITY[n] for n in
                                         ds["observable_quantity"].values.astype(str)) if q.unit})
    return lines + ["", f"Units as the table's ({', '.join(units)}).", ""]


def _fit(ds):
    f = {k: float(ds[k]) for k in ("fitted_lx", "fitted_lx_se", "fitted_ly", "fitted_ly_se",
                                   "fitted_area", "fitted_area_se", "fitted_aspect",
                                   "fitted_aspect_se", "chi2_min", "chi2_today", "delta_chi2",
                                   "p_value", "scale_factor", "today_area", "today_aspect")}
    dof = int(ds["fit_dof"])
    c = ds["fit_cov"].values
    rho = c[0, 1] / np.sqrt(c[0, 0] * c[1, 1]) if np.isfinite(c).all() else np.nan
    per = f["chi2_min"] / dof if dof > 0 else np.nan
    lines = ["## The fitted box", "",
             f"- Lx = {f['fitted_lx']:.3f} ± {f['fitted_lx_se']:.3f} m, "
             f"Ly = {f['fitted_ly']:.3f} ± {f['fitted_ly_se']:.3f} m",
             f"- area A = {f['fitted_area']:.4f} ± {f['fitted_area_se']:.4f} m² "
             f"({100 * (f['fitted_area'] / f['today_area'] - 1):+.1f} % from today's "
             f"{f['today_area']:.4f} m²), aspect Lx/Ly = {f['fitted_aspect']:.3f} ± "
             f"{f['fitted_aspect_se']:.3f} (today's {f['today_aspect']:.3f}); the two "
             f"correlate by {rho:+.2f}",
             f"- χ² = {f['chi2_min']:.1f} for {dof} degrees of freedom (χ²/dof = {per:.2f}, "
             f"P = {f['p_value']:.2g}); at today's box χ² = {f['chi2_today']:.1f}, "
             f"Δχ² = {f['delta_chi2']:.1f}",
             "- uncertainties: the Gauss–Newton covariance at the minimum (the Δχ² = 1 "
             "ellipse)" + (f"; scaled by √(χ²/dof) = {f['scale_factor']:.2f} where the "
                           f"observables disagree more than their spreads allow"
                           if f["scale_factor"] > 1 else ""),
             "- inside the grid of boxes run: "
             + ("yes" if int(ds["inside_grid"]) else "**no** (an extrapolation)"), ""]
    return lines


def _table(ds):
    lines = ["## The paper beside today's box and the fitted box", "",
             "Model means (± their standard errors) and (model − paper)/s at each box; s is "
             "one packing's spread with the model's error added, since the paper's table is "
             "one packing.", "",
             "| observable | paper | today's box | (− paper)/s | fitted box | (− paper)/s |",
             "| --- | --- | --- | --- | --- | --- |"]
    for k, o in enumerate(ds["observable"].values.astype(str)):
        q = QUANTITY[str(ds["observable_quantity"].values[k])]
        row = [o, _value(float(ds["paper"].values[k]), q)]
        for a in range(2):
            mean = _pm(float(ds["prediction"].values[k, a]),
                       float(ds["prediction_se"].values[k, a]), q)
            row += [f"{mean} {q.unit}".rstrip(), f"{float(ds['residual'].values[k, a]):+.1f}"]
        lines.append("| " + " | ".join(row) + " |")
    return lines + [""]


def _correlation(ds):
    corr = ds["residual_correlation"].values
    names = ds["quantity"].values.astype(str)
    worst = (np.nan, "", "", "")
    for i, s in enumerate(ds["scene"].values.astype(str)):
        for a in range(len(names)):
            for b in range(a + 1, len(names)):
                r = corr[i, a, b]
                if np.isfinite(r) and not abs(r) <= abs(worst[0] if np.isfinite(worst[0])
                                                        else 0):
                    worst = (r, s, names[a], names[b])
    if not np.isfinite(worst[0]):
        return []
    return [f"The fit counts the observables as independent; the members' residuals "
            f"correlate most between {worst[2]} and {worst[3]} of {worst[1]} "
            f"(r = {worst[0]:+.2f}).", ""]


def markdown(ds):
    """The study's report: the boxes run, each observable's model, the fitted box with its
    uncertainty and chi2, the paper's values beside the models at today's and the fitted
    box, and the verdict."""
    clear = bool(int(ds["clear"]))
    reasons = str(ds["verdict_reasons"].values)
    lines = ["# The box the paper used: a fit over boxes", "",
             "The table's scenes run in each box of a small grid of areas A and aspects "
             "a = Lx/Ly; every observable (a scene's quantity the paper reports, at t = 1 s of "
             "compaction) is modelled linearly in ln A and ln a over the members, and the box "
             "minimising χ² = Σ ((model − paper)/s)² is fitted.", ""]
    lines += _grid(ds) + _models(ds) + _fit(ds) + _table(ds) + _correlation(ds)
    lines += ["## Verdict", ""]
    if clear:
        lines += [f"The evidence is clear (the observables agree on one box, P ≥ "
                  f"{float(ds.attrs['p_consistent']):g}; today's box is excluded, Δχ² ≥ "
                  f"{float(ds.attrs['delta_chi2_clear']):g}; the fit lies within the grid): "
                  f"the paper's box is {float(ds['fitted_lx']):.3f} × "
                  f"{float(ds['fitted_ly']):.3f} m. A clear fit is reason to make it the default "
                  "(docs/physics.md, \"The box\"); this study does not change the default box "
                  "itself.", ""]
    else:
        lines += ["The evidence is not clear, so today's default box stays: "
                  + reasons + ".", ""]
    lines += ["A looser packing in the paper's runs (a lower solid fraction) would raise its "
              "heights as a smaller area does; the strains alone cannot tell the two apart, "
              "the stresses (σ33 about the weight over the area) can.", ""]
    return "\n".join(lines)
