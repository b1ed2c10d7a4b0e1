"""Figures of the numerical studies: error against run time of the two integrators.

Units: run times s, errors relative (1). Every number drawn comes from the study's summary
dataset (:func:`granular.studies.error_vs_runtime.summary.summarise`), its settings included
(the target accuracy, the round-off floor, the fitted range, the largest step).
"""

import numpy as np
from matplotlib import ticker
from matplotlib.lines import Line2D

from . import style as F
from .style import plt

LABELS = {
    "restitution": "$e$",
    "contact_time": "$t_c$",
    "peak_overlap": "$h_{max}$",
    "rebound_speed": "$v_{out}$",
    "transition_time": "$t^*$",
    "final_speed": "$v_f$",
    "sigma33": r"$\sigma_{33}$",
    "bottom_reaction": r"$R_{bottom}$",
    "positions": r"$x_{final}$",
}
"""Short symbols of the quantities in the figure (restitution, contact time, peak overlap,
rebound speed, transition time, rolling speed, sigma_33 of Eq. 1, bottom reaction, final
positions)."""


def _defaults(summary):
    """scheme -> default dt_fraction of a summary dataset."""
    return dict(zip(summary["scheme_name"].values.astype(str),
                    summary["default_dt_fraction"].values.astype(float)))


CASE_TITLES = {"hooke": "damped Hooke impact", "hertz": "undamped Hertz impact",
               "sliding": "sliding to rolling"}
SCHEME_LABELS = {"gear5": "Gear-5", "verlet": "Verlet"}
FIGSIZE = (7.0, 4.6)
"""Size (in) of the error-against-run-time figure: two journal columns, 2 x 3 panels."""


def _case_title(name):
    if name.startswith("compaction_mu"):
        return f"paper compaction, $\\mu$ = {name[len('compaction_mu'):]}"
    return CASE_TITLES.get(name, name)


def fit_index(summary):
    """(case, quantity, scheme) -> index along the summary's ``fit`` dimension."""
    keys = [summary[k].values.astype(str) for k in ("fit_case", "fit_quantity", "fit_scheme")]
    return {(c, q, s): k for k, (c, q, s) in enumerate(zip(*keys))}


def order_text(summary, k):
    """The observed order of fit ``k`` as the figure and table print it ('exact' at round-off)."""
    if int(summary["exact_to_roundoff"].values[k]):
        return "exact"
    p = summary["order"].values[k]
    return f"p = {p:.1f}" if np.isfinite(p) else "p = n/a"


def error_vs_runtime(summary, out):
    """Error against run time, one log-log panel per case, both integrators (Gear-5 solid
    line and filled circles, Verlet dashed line and open squares), one colour per quantity;
    the fitted order in the legend; the target accuracy dotted; the runs at the default
    dt_fraction ringed; the last panel explains. Drawn from the summary dataset of
    :func:`summarise` only. Writes the PNG ``out``."""
    cases = list(dict.fromkeys(summary["case"].values.astype(str)))
    fits = fit_index(summary)
    roundoff = float(summary.attrs["roundoff"])
    case, qty, sch = (summary[k].values.astype(str) for k in ("case", "quantity", "scheme"))
    frac, err, rt, stable = (summary[k].values for k in ("dt_fraction", "error", "run_time", "stable"))
    target = float(summary.attrs["target_accuracy"])
    defaults = _defaults(summary)
    with plt.rc_context(F.STYLE):
        fig = plt.figure(figsize=FIGSIZE, layout="constrained")
        try:
            ncol = 3
            nrow = int(np.ceil((len(cases) + 1) / ncol))
            axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
            for ax, name in zip(axes, cases):
                quantities = list(dict.fromkeys(qty[case == name]))
                drawn, handles = [], []
                for qi, q in enumerate(quantities):
                    orders = []
                    for scheme, (ls, mk) in (("gear5", ("-", "o")), ("verlet", ("--", "s"))):
                        sel = (case == name) & (qty == q) & (sch == scheme) & (stable == 1)
                        if not sel.any():
                            continue
                        o = np.argsort(frac[sel])
                        x, y, f = rt[sel][o], np.maximum(err[sel][o], roundoff), frac[sel][o]
                        drawn.append(y)
                        orders.append(order_text(summary, fits[name, q, scheme]))
                        ax.plot(x, y, ls=ls, marker=mk, color=F.COLORS[qi], ms=3.0, lw=0.9,
                                mfc="white" if scheme == "verlet" else F.COLORS[qi], mew=0.8)
                        near = np.abs(f / defaults[scheme] - 1.0) < 0.05
                        ax.plot(x[near], y[near], ls="none", marker="o", ms=7.0, mfc="none",
                                mec="0.15", mew=0.6, zorder=4)
                    orders = [o.replace("p = ", "") for o in orders]
                    text = ("exact" if set(orders) == {"exact"}
                            else "p = " + " | ".join(orders))
                    handles.append(Line2D([], [], color=F.COLORS[qi], lw=1.2,
                                          label=f"{LABELS.get(q, q)}: {text}"))
                ax.axhline(target, color="0.45", ls=":", lw=0.9)
                ax.set_xscale("log")
                ax.set_yscale("log")
                ys = np.concatenate(drawn) if drawn else np.array([target])
                lo, hi = np.log10(ys.min()), np.log10(max(ys.max(), target)) + 0.5
                room = 0.09 * len(handles) + 0.06        # axes fraction the legend takes
                lo -= max(0.3, room * (hi - lo) / (1.0 - room))
                ax.set_ylim(10.0 ** lo, 10.0 ** hi)
                ax.xaxis.set_minor_formatter(ticker.NullFormatter())
                ax.yaxis.set_major_locator(ticker.LogLocator(numticks=8))
                ax.yaxis.set_minor_formatter(ticker.NullFormatter())
                ax.set_title(_case_title(name))
                ax.set_xlabel("run time (s)")
                ax.set_ylabel("relative error")
                ax.legend(handles=handles, loc="lower left", fontsize=6,
                          handlelength=1.6, borderaxespad=0.3, labelspacing=0.2)
            for ax in axes[len(cases):]:
                ax.axis("off")
            axes[len(cases)].text(
                0.02, 0.98,
                "Best wall time of repeated runs, numba\n"
                "compilation excluded; dt from 0.0025 of the\n"
                f"contact period to {summary.attrs['limit_fraction']:g} of each scheme's\n"
                "single-contact stability bound.\n\n"
                "solid, filled: Gear-5; dashed, open: Verlet.\n"
                "p = Gear-5 | Verlet: observed order, slope\n"
                f"of log error against log dt for dt/t_c <= {summary.attrs['fit_max_fraction']:g};\n"
                "exact: round-off only.\n"
                "ringed: the default dt/t_c (" + ", ".join(
                    f"{SCHEME_LABELS.get(k, k)} {v:g}" for k, v in defaults.items()) + ").\n"
                f"dotted: {100 * target:g} % error.\n"
                f"errors below {roundoff:g} drawn at {roundoff:g}.\n"
                "impacts and sliding: against closed forms;\n"
                "compaction: against the same scheme\n"
                "at half the finest dt.",
                transform=axes[len(cases)].transAxes, va="top", fontsize=6.5, linespacing=1.3)
            F._save(fig, out, F._sources(summary))
        finally:
            plt.close(fig)
