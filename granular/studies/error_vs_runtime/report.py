"""The study's table (Markdown), from its summary dataset only."""

import numpy as np

from ...analysis.quantities import SCHEME_LABELS
from .cases import QUANTITIES
from .summary import CRITICAL, FIT_MAX_FRACTION, ROUNDOFF, TARGET, defaults_of


def _g(x, fmt=".3g"):
    return "-" if x is None or not np.isfinite(x) else format(x, fmt)


def markdown(summary):
    """The study's table (Markdown) from the summary dataset: per case, quantity and scheme
    the observed order, the error and run time at the default dt_fraction, the largest
    fraction within the target accuracy (tested, and from the fitted power law), the
    largest stable fraction; then the recommendation."""
    target = float(summary.attrs.get("target_accuracy", TARGET))
    defaults = defaults_of(summary)
    case, qty, sch = (summary[k].values.astype(str) for k in ("case", "quantity", "scheme"))
    frac, rt = summary["dt_fraction"].values, summary["run_time"].values
    cpu = (summary["cpu_time"].values if "cpu_time" in summary
           else np.full(rt.shape, np.nan))
    lines = [
        "# Error against run time",
        "",
        f"Relative error of each quantity against its closed form (impacts, sliding) or "
        f"against the same scheme's run at half the finest step (paper compaction), for time "
        f"steps given as dt_fraction = dt / contact period. Order p: slope of log error "
        f"against log dt for dt_fraction <= {FIT_MAX_FRACTION:g}; 'exact': every error is "
        f"round-off (< {ROUNDOFF:g}). Run times: wall-clock seconds, best of repeats, numba "
        f"compilation excluded; the CPU time of the same runs shows how much other load on "
        f"the machine slowed them. Target accuracy {100 * target:g} %. 'At the default': at "
        f"each scheme's default dt_fraction ("
        + ", ".join(f"{SCHEME_LABELS.get(k, k)} {v:g}" for k, v in defaults.items()) + ").",
        "",
        f"| case | quantity | scheme | order p | error at the default "
        f"| run time at the default (s) | CPU time (s) "
        f"| largest dt_fraction within {100 * target:g} % (tested) "
        f"| same, from fit | largest stable dt_fraction |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for k, (c, q, s) in enumerate(zip(*(summary[v].values.astype(str)
                                        for v in ("fit_case", "fit_quantity", "fit_scheme")))):
        sel = (case == c) & (qty == q) & (sch == s)
        near = np.argmin(np.abs(np.log(frac[sel] / defaults[s])))
        exact = int(summary["exact_to_roundoff"].values[k])
        order = "exact" if exact else _g(summary["order"].values[k], ".2f")
        fit_f = summary["fraction_from_fit"].values[k]
        top = summary["largest_stable_fraction"].values[k]
        fit_text = (f"> {top:.4g} (stable limit)" if np.isfinite(fit_f) and fit_f > top
                    else _g(fit_f, ".3g"))
        at_default = summary["error_at_default"].values[k]
        at_default = f"< {ROUNDOFF:g}" if exact else _g(at_default, ".2e")
        lines.append(
            f"| {c} | {q} | {SCHEME_LABELS.get(s, s)} | {order} "
            f"| {at_default} | {_g(rt[sel][near], '.3g')} | {_g(cpu[sel][near], '.3g')} "
            f"| {_g(summary['fraction_within_target'].values[k], '.4g')} "
            f"| {fit_text} "
            f"| {_g(summary['largest_stable_fraction'].values[k], '.4g')} |")
    unstable = [(c, s, f) for c, q, s, f, st in zip(case, qty, sch, frac, summary["stable"].values)
                if not st and q == QUANTITIES["compaction"][0]]
    lines += ["", "## Recommended time step", ""]
    for scheme, f, by in zip(summary["scheme_name"].values.astype(str),
                             summary["recommended_dt_fraction"].values,
                             summary["recommendation_set_by"].values.astype(str)):
        default = defaults[scheme]
        verdict = ("the default" if np.isclose(f, default, rtol=0.05) else
                   ("larger than the default" if f > default else "smaller than the default"))
        lines.append(f"- {SCHEME_LABELS.get(scheme, scheme)}: dt_fraction = {_g(f, '.4g')} keeps "
                     f"{', '.join(CRITICAL)} within {100 * target:g} % in every case "
                     f"(set by {by}); {verdict} {default:g}.")
    if unstable:
        lines += ["", "Runs the guard stopped (unstable below the single-contact bound: a dense "
                      "packing lowers it):"]
        lines += [f"- {c}, {SCHEME_LABELS.get(s, s)}, dt_fraction = {f:.4g}"
                  for c, s, f in unstable]
    if "spread_case" in summary.coords:
        lines += _spread(summary, case, qty, sch)
    if "reference_difference" in summary:
        lines += ["", "Difference of the two schemes' reference compaction runs (bounds the "
                      "accuracy of the self-convergence errors):"]
        d = summary["reference_difference"]
        for c in d["compaction_case"].values.astype(str):
            vals = ", ".join(f"{q} {float(d.sel(compaction_case=c, compaction_quantity=q)):.2e}"
                             for q in d["compaction_quantity"].values.astype(str))
            lines.append(f"- {c}: {vals}")
    return "\n".join(lines) + "\n"


def _spread(summary, case, qty, sch):
    """The section that sets σ33's discretisation error at each scheme's default step beside
    its spread over the ensemble of the same scene (packing noise)."""
    fit = {(c, q, s): k for k, (c, q, s) in enumerate(zip(*(
        summary[v].values.astype(str) for v in ("fit_case", "fit_quantity", "fit_scheme"))))}
    lines = ["", "## Numerical error against the packing's spread", "",
             "σ33 of Eq. 1: its discretisation error at each scheme's default time step (this "
             "study's compaction, relative to the same scheme at half the finest step) beside "
             "its standard deviation over the scene's ensemble of generator seeds at t = 1 s "
             "of compaction (relative to the ensemble's mean; results/tables/stress_ensemble.nc).",
             "", "| case | scheme | error at the default | ensemble std / mean (seeds) "
             "| error / spread |", "| --- | --- | --- | --- | --- |"]
    for c, rel, n in zip(summary["spread_case"].values.astype(str),
                         summary["spread_relative"].values, summary["spread_members"].values):
        for s in dict.fromkeys(sch[(case == c) & (qty == "sigma33")]):
            err = float(summary["error_at_default"].values[fit[c, "sigma33", s]])
            ratio = err / rel
            words = (f"{1 / ratio:.3g} times below the spread" if ratio < 1
                     else f"**{ratio:.3g} times above the spread**")
            lines.append(f"| {c} | {SCHEME_LABELS.get(s, s)} | {_g(err, '.2e')} | "
                         f"{_g(rel, '.2e')} ({int(n)}) | {_g(ratio, '.2g')}: {words} |")
    return lines
