"""Figures of the numerical studies: error against run time of the two integrators, the
sensitivity of the paper's table to the inputs the paper leaves open, the paper's scenes
on both engines, the stresses of the table's packings against their structure, and the fit
of the paper's box.

Units: run times s, errors relative (1), shifts in standard deviations of an ensemble (1),
stresses Pa, areas m2, residuals in spreads of a packing (1), order parameters and fractions
1, wall distances in mean diameters (1).
Every number drawn comes from the study's dataset
(:func:`granular.studies.error_vs_runtime.summary.summarise`,
:func:`granular.studies.sensitivity.summary.sensitivity_dataset`), its settings included
(the target accuracy, the round-off floor, the fitted range, the largest step; the
significance of a shift).
"""

import numpy as np
from matplotlib import ticker
from matplotlib.lines import Line2D

from ..analysis.janssen import apparent_mass
from ..analysis.quantities import FIELD_QUANTITIES, QUANTITIES, SCHEME_LABELS
from ..analysis.tables import summary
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
    frac, err, rt, stable = (summary[k].values
                             for k in ("dt_fraction", "error", "run_time", "stable"))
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
                "of log error against log dt for dt/t_c <= "
                f"{summary.attrs['fit_max_fraction']:g};\n"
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


SHIFT_LIMIT = 4.0
"""Shifts (in ensemble standard deviations) beyond this take the colour map's end colour."""


def sensitivity(ds, out):
    """The sensitivity study (``sensitivity.nc``): per scene a panel of every quantity's
    shift under each variant (colour and number, in standard deviations of the ensemble;
    grey where within two standard errors of zero), and per frictional scene the lateral
    walls' share of the weight against the settling threshold (members as dots, mean ± std).
    Writes the PNG ``out``."""
    quantities = QUANTITIES + FIELD_QUANTITIES
    significant = float(ds.attrs["significant"])
    variants = [v for v in ds["variant"].values.astype(str) if v != "baseline"]
    scenes = ds["scene"].values.astype(str)
    frictional = [s for s in scenes if float(ds["friction"].sel(scene=s)) > 0]
    symbols = [q.symbol for q in quantities]
    with plt.rc_context(F.STYLE):
        width = 1.6 + 0.55 * len(variants) * len(scenes) + 2.4 * bool(frictional)
        fig = plt.figure(figsize=(max(width, 5.0), 0.18 * len(symbols) + 1.6),
                         layout="constrained")
        try:
            ratios = [len(variants)] * len(scenes) + [4.5] * bool(frictional)  # 0.55 in a column
            axes = fig.subplots(1, len(ratios), squeeze=False, width_ratios=ratios).ravel()
            image = None
            for ax, scene in zip(axes, scenes):
                sh = ds["shift"].sel(scene=scene).transpose("quantity", "variant")
                se = ds["shift_se"].sel(scene=scene).transpose("quantity", "variant")
                values = sh.sel(variant=variants).values
                errors = se.sel(variant=variants).values
                image = ax.imshow(np.clip(values, -SHIFT_LIMIT, SHIFT_LIMIT), cmap="RdBu_r",
                                  vmin=-SHIFT_LIMIT, vmax=SHIFT_LIMIT, aspect="auto")
                for (i, j), v in np.ndenumerate(values):
                    if not np.isfinite(v):
                        continue
                    noise = np.isfinite(errors[i, j]) and abs(v) <= significant * errors[i, j]
                    dark = abs(v) > 0.6 * SHIFT_LIMIT
                    ax.text(j, i, f"{v:+.1f}", ha="center", va="center", fontsize=4.5,
                            color="0.55" if noise else ("w" if dark else "k"))
                ax.set_xticks(range(len(variants)), variants, rotation=60, ha="right",
                              fontsize=5)
                ax.set_yticks(range(len(symbols)), symbols if ax is axes[0] else [],
                              fontsize=5)
                ax.tick_params(length=0)
                ax.set_title(scene)
            if image is not None:
                cb = fig.colorbar(image, ax=axes[:len(scenes)], shrink=0.6, aspect=30)
                cb.set_label("shift (ensemble std)")
            if frictional:
                ax = axes[-1]
                q = next(q for q in quantities if q.name == "lateral_weight_fraction")
                ticks = set()
                for k, scene in enumerate(frictional):
                    for v in ["baseline"] + variants:
                        kind = str(ds["variant_kind"].sel(variant=v).values)
                        if kind not in ("ensemble", "scene: settle"):
                            continue
                        t = float(ds["settle_threshold"].sel(variant=v, scene=scene))
                        ticks.add(t)
                        vals = ds[q.name].sel(variant=v, scene=scene).values * q.scale
                        s = summary(vals)
                        judged = str(ds["settle_energy"].sel(variant=v, scene=scene).values)
                        mk = "o" if judged == "total" else "s"
                        ax.plot(np.full(s["n"], t), vals[np.isfinite(vals)], mk, ms=2.0,
                                color="0.6", mfc="none" if mk == "s" else "0.6")
                        ax.errorbar(t * 1.25, s["mean"], yerr=s["std"], fmt=mk,
                                    color=F.COLORS[k], ms=3, capsize=1.5)
                ax.set_xscale("log")
                ax.set_xticks(sorted(ticks), [f"{t:.2g}" for t in sorted(ticks)])
                ax.xaxis.set_minor_locator(ticker.NullLocator())
                ax.set_xlim(min(ticks) / 2, max(ticks) * 2.5)
                ax.set_xlabel("settling threshold (J)")
                ax.set_ylabel("lateral walls' share of the weight (%)")
                ax.set_title("; ".join(frictional) + "\nsettling judged on ○ the total, "
                             "□ the translational energy", fontsize=6)
            F._save(fig, out, F._sources(ds))
        finally:
            plt.close(fig)


def janssen(ds, out):
    """The Janssen study (``janssen.nc``): the apparent mass on the bottom against the filled
    mass for each lateral wall friction, with the bottom lowered (filled markers, Janssen's
    fitted saturation as a line, m_s dashed) and as settled (open markers), and the
    hydrostatic line M_app = M (left); the fitted K per wall friction with its standard
    error for both states (right). Writes the PNG ``out``."""
    F._require(ds, ("filled_mass", "bottom_force", "bottom_force_lowered", "column_weight",
                    "saturation_mass", "k_ratio", "fit_state"), "Janssen figure")
    states = ds["fit_state"].values.astype(str)
    fit_mu = ds["fit_wall_friction"].values
    mus = sorted(set(fit_mu.tolist()))
    mu_col = ds["wall_friction"].values
    g = ds["column_weight"].values / ds["filled_mass"].values
    with F._figure("janssen") as fig:
        left, right = fig.subplots(1, 2, width_ratios=[1.6, 1.0])
        top = float(ds["filled_mass"].max()) * 1.05
        left.plot([0, top], [0, top], ":", color="0.5", label="hydrostatic, M_app = M")
        grid = np.linspace(0.0, top, 200)
        for k, mu in enumerate(mus):
            c = F.COLORS[k]
            sel = mu_col == mu
            m = ds["filled_mass"].values[sel]
            left.plot(m, ds["bottom_force_lowered"].values[sel] / g[sel], "o", color=c,
                      label=f"μ_w = {mu:g}")
            left.plot(m, ds["bottom_force"].values[sel] / g[sel], "o", mfc="none", color=c)
            i = int(np.flatnonzero((states == "bottom lowered") & (fit_mu == mu))[0])
            m_s = float(ds["saturation_mass"].values[i])
            left.plot(grid, apparent_mass(grid, m_s), "-", color=c, lw=0.8)
            left.axhline(m_s, color=c, lw=0.5, ls="--")
        left.set_xlim(0, top)
        left.set_ylim(0, top * 0.85)
        left.set_xlabel("filled mass M (kg)")
        left.set_ylabel("apparent mass W_bottom/g (kg)")
        left.legend(loc="upper left", title="● bottom lowered, ○ settled")
        for state, mk, face in (("bottom lowered", "o", None), ("settled", "o", "none")):
            sel = states == state
            right.errorbar(fit_mu[sel], ds["k_ratio"].values[sel],
                           yerr=ds["k_ratio_se"].values[sel], fmt=mk, mfc=face,
                           color=F.COLORS[0] if face is None else "0.4", capsize=2,
                           label=state)
        right.set_xlabel("wall friction μ_w")
        right.set_ylabel("Janssen's K (fitted)")
        right.set_xlim(0, max(mus) * 1.2)
        right.set_ylim(0, None)
        right.legend(loc="best")
        F._save(fig, out, F._sources(ds))


ENGINE_QUANTITIES = ("eq1_xx", "eq1_yy", "eq1_zz", "eq2_zz", "vertical_strain",
                     "lateral_weight_fraction", "solid_fraction")
"""The table quantities the engines figure shows."""


WALL_SHARE_QUANTITIES = ("lateral_weight_fraction", "eq1_xx", "eq1_yy", "eq1_zz", "eq2_zz",
                         "vertical_strain")
"""The table quantities the wall-share figure shows."""


def _labelled(ds, out, dim, shown):
    """Per scene (rows) and quantity of ``shown`` (columns) the members of each label of
    ``dim`` as dots and their mean ± std, in the quantity's display unit; the title of a panel
    gives each other label's paired difference in standard deviations (``difference``), and
    a dashed line the paper's value where the dataset has one (``paper_<quantity>``). Writes
    ``out``."""
    quantities = [q for q in QUANTITIES if q.name in shown]
    labels = list(ds[dim].values.astype(str))
    scenes = list(ds["scene"].values.astype(str))
    colours = {e: f"C{k}" for k, e in enumerate(labels)}
    with plt.rc_context(F.STYLE):
        fig, axes = plt.subplots(len(scenes), len(quantities), squeeze=False,
                                 figsize=(1.25 * len(quantities) + 0.6, 1.7 * len(scenes) + 0.5),
                                 layout="constrained")
        try:
            for r, scene in enumerate(scenes):
                for c, q in enumerate(quantities):
                    ax = axes[r, c]
                    for k, e in enumerate(labels):
                        v = ds[q.name].sel({dim: e, "scene": scene}).values * q.scale
                        s = summary(v / q.scale)
                        ax.plot(np.full(len(v), k) + np.linspace(-0.12, 0.12, len(v)), v, ".",
                                color=colours[e], ms=2.5, alpha=0.7)
                        if s["n"]:
                            ax.errorbar(k + 0.3, s["mean"] * q.scale, s["std"] * q.scale,
                                        fmt="o", color=colours[e], ms=3, capsize=2, lw=0.8)
                    if f"paper_{q.name}" in ds:
                        paper = float(ds[f"paper_{q.name}"].sel(scene=scene))
                        if np.isfinite(paper):
                            ax.axhline(paper * q.scale, color="k", ls="--", lw=0.6)
                    d = ds["difference"].sel(scene=scene, quantity=q.name).values[1:]
                    ax.set_title(f"{q.symbol}\n" + " ".join(f"{x:+.1f}σ" for x in d),
                                 fontsize=5.5)
                    ax.set_xticks(range(len(labels)), labels if r == len(scenes) - 1
                                  else [], rotation=45, ha="right", fontsize=5)
                    ax.set_xlim(-0.5, len(labels) - 0.3)
                    ax.tick_params(labelsize=5)
                    if c == 0:
                        ax.set_ylabel(f"{scene}\n({q.unit})" if q.unit else scene, fontsize=6)
                    elif q.unit:
                        ax.set_ylabel(f"({q.unit})", fontsize=5)
            F._save(fig, out, F._sources(ds))
        finally:
            plt.close(fig)


def engines(ds, out):
    """The engines study (``engines.nc``): per scene (rows) and quantity (columns) each
    engine's members as dots and their mean ± std, in the quantity's display unit; the title
    of a panel gives each other engine's paired difference in standard deviations. Writes the
    PNG ``out``."""
    _labelled(ds, out, "engine", ENGINE_QUANTITIES)


def wall_share(ds, out):
    """The wall-share study (``wall_share.nc``): per scene and quantity each variant of the
    tangential law's members as dots and their mean ± std, the paper's value dashed; the
    title of a panel gives each variant's paired difference from this project's law in
    standard deviations. Writes the PNG ``out``."""
    _labelled(ds, out, "tangential", WALL_SHARE_QUANTITIES)


STRUCTURE_MEASURES = (("q6_global", "global $Q_6$"), ("crystal_fraction", "crystal-like fraction"),
                      ("coverage", "wall contact-layer coverage"))
"""The structure figure's abscissae (variable, label): the wall's averaged over the walls."""


def structure(ds, out):
    """The structure study (its ``structure.nc``): per scene (rows) σ11 (filled) and σ22
    (open) of every member against its global Q6, crystal-like fraction and wall-layer coverage
    (averaged over the four lateral walls), the more compressive σ11 mode in the second colour;
    last column the lateral walls' mean density profile n(h)/n̄ of each mode against h in mean
    diameters. Writes the PNG ``out``."""
    F._require(ds, ("eq1_xx", "eq1_yy", "mode", "density_profile", "mean_diameter")
               + tuple(m for m, _ in STRUCTURE_MEASURES), "structure figure")
    scenes = list(ds["scene"].values.astype(str))
    with F._figure("structure") as fig:
        axes = fig.subplots(len(scenes), len(STRUCTURE_MEASURES) + 1, squeeze=False)
        for r, scene in enumerate(scenes):
            one = ds.sel(scene=scene)
            mode = one["mode"].values
            for c, (name, label) in enumerate(STRUCTURE_MEASURES):
                v = one[name]
                x = (v.mean("lateral_wall") if "lateral_wall" in v.dims else v).values
                ax = axes[r, c]
                for m, colour in ((0, F.COLORS[0]), (1, F.COLORS[1])):
                    sel = mode == m
                    ax.plot(x[sel], one["eq1_xx"].values[sel], "o", color=colour, ms=3.5)
                    ax.plot(x[sel], one["eq1_yy"].values[sel], "s", mfc="none", color=colour,
                            ms=3.5)
                ax.set_xlabel(label)
                if c == 0:
                    ax.set_ylabel(f"{scene}\nstress (Pa)")
            ax = axes[r, -1]
            h = ds["wall_distance"].values / float(one["mean_diameter"].mean())
            for m, colour in ((0, F.COLORS[0]), (1, F.COLORS[1])):
                sel = mode == m
                if sel.any():
                    p = one["density_profile"].values[sel].mean(axis=(0, 1))
                    ax.plot(h, p, "-", color=colour, lw=0.8, label=f"σ11 mode {m}")
            ax.set_xlabel("h (mean diameters)")
            ax.set_ylabel(r"$n(h)/\bar n$")
            ax.legend(loc="upper right", fontsize=6)
        axes[0, 0].legend(handles=[Line2D([], [], ls="", marker="o", color="0.3", label="σ11"),
                                   Line2D([], [], ls="", marker="s", mfc="none", color="0.3",
                                          label="σ22")], loc="best", fontsize=6)
        F._save(fig, out, F._sources(ds))


def box_fit(ds, out):
    """The box fit (its ``box_fit.nc``): left, Δχ² over area and aspect (contours at 2.30,
    6.18 and 11.8: 68 %, 95 % and 3 σ for two parameters) with the boxes run (today's
    filled) and the fitted box with its Gauss-Newton 1-σ ellipse; right, each observable's
    (model − paper)/s at today's box and at the fitted one. Writes the PNG ``out``."""
    F._require(ds, ("chi2_map", "chi2_min", "box_area", "box_aspect", "residual", "fit_cov",
                    "fitted_area", "fitted_aspect"), "box fit figure")
    with F._figure("box_fit") as fig:
        left, right = fig.subplots(1, 2, width_ratios=(1.0, 1.1))
        area, aspect = ds["map_area"].values, ds["map_aspect"].values
        dchi = ds["chi2_map"].values - float(ds["chi2_min"])
        if np.isfinite(dchi).all() and (dchi < 11.8).any():
            cs = left.contour(area, aspect, dchi.T, levels=[2.30, 6.18, 11.8],
                              colors=[F.COLORS[0], F.COLORS[5], "0.6"], linewidths=0.8)
            left.clabel(cs, fmt={2.30: "68 %", 6.18: "95 %", 11.8: "3σ"}, fontsize=5)
        today = ds["box_today"].values.astype(bool)
        left.plot(ds["box_area"].values[~today], ds["box_aspect"].values[~today], "s",
                  mfc="none", color="0.3", ms=4, label="boxes run")
        left.plot(ds["box_area"].values[today], ds["box_aspect"].values[today], "s",
                  color="0.3", ms=4, label="today's box")
        a, r = float(ds["fitted_area"]), float(ds["fitted_aspect"])
        if np.isfinite(a):
            c = ds["fit_cov"].values
            w, v = np.linalg.eigh(c)
            t = np.linspace(0, 2 * np.pi, 100)
            e = v @ (np.sqrt(np.maximum(w, 0))[:, None] * np.array([np.cos(t), np.sin(t)]))
            left.plot(a * np.exp(e[0]), r * np.exp(e[1]), "-", color=F.COLORS[1], lw=0.8)
            left.plot([a], [r], "*", color=F.COLORS[1], ms=7, label="fitted")
        left.set_xlabel("area $A$ (m$^2$)")
        left.set_ylabel("aspect $L_x/L_y$")
        left.legend(loc="best", fontsize=6)
        names = list(ds["observable"].values.astype(str))
        k = np.arange(len(names))
        res = ds["residual"].values
        for j, (label, colour, dy) in enumerate((("today's box", "0.4", -0.15),
                                                 ("fitted box", F.COLORS[1], 0.15))):
            right.plot(res[:, j], k + dy, "o", color=colour, ms=3.5, label=label)
        right.axvline(0, color="0.7", lw=0.6)
        for x in (-2, 2):
            right.axvline(x, color="0.85", lw=0.6, ls="--")
        symbols = {q.name: q.symbol for q in QUANTITIES}
        right.set_yticks(k, [f"{n.split(':')[0]}: {symbols.get(n.split(':')[1], '')}"
                             for n in names], fontsize=5.5)
        right.invert_yaxis()
        right.set_xlabel("(model − paper)/s")
        right.legend(loc="best", fontsize=6)
        F._save(fig, out, F._sources(ds))
