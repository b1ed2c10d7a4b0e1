"""Figures of a friction and particle-count sweep, from its summary dataset (``summary.nc``,
:func:`granular.io.datasets.sweep_summary_dataset`).

Units: stresses in Pa (negative in compression), ratios and fractions dimensionless (1).

:func:`sweep_figures` writes ``stress_vs_N.png`` (shear-stress magnitude, Pa, and
normal-stress anisotropy against N, one line per μ; the paper expects both to vanish as N
grows), ``walls_vs_mu.png`` (lateral-to-vertical stress ratio of Eq. 1 and the fraction of
the weight carried by the lateral walls against μ, one line per N) and
``solid_fraction_vs_mu.png`` (solid fraction against μ, one line per N). Where a (μ, N) pair
has several seeds the mean is drawn with error bars spanning the min-max over the seeds (the
legend says so); with one seed, plain markers and lines. The numbers drawn are those of
:func:`sweep_statistics`. Style and writing: :mod:`granular.plots.style`.
"""

import os

import numpy as np
from matplotlib import ticker

from .style import COLORS, _figure, _require, _save, _sources

SWEEP_VARIABLES = ("shear_stress", "normal_anisotropy", "stress_ratio",
                   "lateral_weight_fraction", "solid_fraction")


def sweep_statistics(summary, variable, x, group):
    """Statistics of ``summary[variable]`` over seeds, per (group, x) pair of the case
    coordinates ``group`` and ``x`` (``"friction"`` or ``"count"``).

    Returns a list, one dict per distinct ``group`` value (ascending): ``group`` (value),
    ``x`` (distinct x values, ascending), ``mean``, ``low`` (min), ``high`` (max) and
    ``n`` (number of cases, i.e. seeds) at each x. NaN values are left out."""
    g = np.asarray(summary[group].values, float)
    xv = np.asarray(summary[x].values, float)
    val = np.asarray(summary[variable].values, float)
    out = []
    for gv in np.unique(g):
        sel = g == gv
        xs = np.unique(xv[sel])
        rows = {"group": float(gv), "x": xs, "mean": [], "low": [], "high": [], "n": []}
        for xx in xs:
            v = val[sel & (xv == xx)]
            v = v[np.isfinite(v)]
            rows["n"].append(len(v))
            rows["mean"].append(v.mean() if len(v) else np.nan)
            rows["low"].append(v.min() if len(v) else np.nan)
            rows["high"].append(v.max() if len(v) else np.nan)
        for k in ("mean", "low", "high", "n"):
            rows[k] = np.asarray(rows[k])
        out.append(rows)
    return out


def _sweep_panel(ax, stats, fmt_label):
    """Draw one sweep panel: mean with min-max bars where a point has several seeds, plain
    markers and lines otherwise. Returns True if any error bar was drawn."""
    bars = False
    markers = "osD^vP*X"
    for k, s in enumerate(stats):
        c, mk = COLORS[k % len(COLORS)], markers[k % len(markers)]
        ax.plot(s["x"], s["mean"], color=c, marker=mk, ms=3.5, lw=1.0, label=fmt_label(s["group"]))
        many = s["n"] > 1
        if np.any(many):
            bars = True
            ax.errorbar(s["x"][many], s["mean"][many],
                        yerr=[s["mean"][many] - s["low"][many], s["high"][many] - s["mean"][many]],
                        fmt="none", ecolor=c, elinewidth=0.7, capsize=2.0, capthick=0.7)
    return bars


def _x_ticks(ax, values, log=False):
    u = np.unique(values)
    if log:
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(ticker.NullFormatter())
    if len(u) <= 6:
        ax.set_xticks(u)
        ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        if log:
            ax.xaxis.set_minor_locator(ticker.NullLocator())
    if log:
        f = np.exp(0.06 * np.log(u.max() / u.min())) if len(u) > 1 else 2.0
        ax.set_xlim(u.min() / f, u.max() * f)
    else:
        span = u.max() - u.min() if len(u) > 1 else max(abs(u[0]), 0.5)
        ax.set_xlim(u.min() - 0.06 * span, u.max() + 0.06 * span)


def sweep_figures(summary, out_dir):
    """Figures of a sweep summary dataset (dim ``case``; coordinates ``friction``, ``count``,
    ``seed``; variables :data:`SWEEP_VARIABLES`): writes ``stress_vs_N.png``,
    ``walls_vs_mu.png`` and ``solid_fraction_vs_mu.png`` in ``out_dir`` and returns their
    paths."""
    _require(summary, ("friction", "count", "seed") + SWEEP_VARIABLES, "sweep_figures")
    os.makedirs(out_dir, exist_ok=True)
    src = _sources(summary)
    paths = []
    mu_label = lambda v: f"$\\mu$ = {v:g}"      # noqa: E731
    n_label = lambda v: f"$N$ = {v:g}"          # noqa: E731

    def two_panels(name, variables, ylabels, x, group, fmt, log):
        path = os.path.join(out_dir, f"{name}.png")
        with _figure(name) as fig:
            axes = fig.subplots(len(variables), 1, sharex=True, squeeze=False)[:, 0]
            bars = False
            for ax, var, yl in zip(axes, variables, ylabels):
                bars |= _sweep_panel(ax, sweep_statistics(summary, var, x, group), fmt)
                ax.set_ylabel(yl)
                _x_ticks(ax, summary[x].values, log)
                lo, hi = ax.get_ylim()
                if lo > 0 and var != "stress_ratio" and var != "solid_fraction":
                    ax.set_ylim(0.0, hi)
            axes[-1].set_xlabel("number of particles $N$" if x == "count"
                                else "friction coefficient $\\mu$")
            title = "mean over seeds; bars: min–max" if bars else None
            axes[0].legend(loc="lower center", bbox_to_anchor=(0.5, 1.0),
                           ncol=min(4, len(np.unique(summary[group].values))),
                           borderaxespad=0.2, columnspacing=1.0, handlelength=1.6,
                           title=title)
            _save(fig, path, src)
        paths.append(path)

    two_panels("stress_vs_N", ("shear_stress", "normal_anisotropy"),
               ("shear stress (Pa)", r"$(\sigma_{\max}-\sigma_{\min})/|\bar\sigma|$"),
               "count", "friction", mu_label, True)
    two_panels("walls_vs_mu", ("stress_ratio", "lateral_weight_fraction"),
               (r"$\bar\sigma_{\mathrm{lateral}}/\sigma_{33}$", r"$R_{\mathrm{lateral},z}/W$"),
               "friction", "count", n_label, False)
    two_panels("solid_fraction_vs_mu", ("solid_fraction",), ("solid fraction",),
               "friction", "count", n_label, False)
    return paths
