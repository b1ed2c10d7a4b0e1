"""The Markdown report of the Janssen study (``results/studies/janssen.md``)."""

import itertools
import math

import numpy as np

from ...analysis.janssen import saturation_fraction


def _pm(value, se, fmt="{:.3g}"):
    return f"{fmt.format(value)} ± {fmt.format(se)}"


def k_drift(ds, state):
    """``(spread, worst_z)`` of the fits of ``state``: the largest difference of K between two
    wall frictions over their mean, and the largest difference in units of its standard
    error (NaN with one wall friction)."""
    sel = ds["fit_state"].values.astype(str) == state
    k, se = ds["k_ratio"].values[sel], ds["k_ratio_se"].values[sel]
    spread = float((k.max() - k.min()) / k.mean())
    zs = [abs(k[a] - k[b]) / math.hypot(se[a], se[b])
          for a, b in itertools.combinations(range(len(k)), 2) if math.hypot(se[a], se[b]) > 0]
    return spread, float(max(zs)) if zs else math.nan


def _fits(ds):
    """``{(state, mu_w): fit index}``."""
    return {(str(s), float(m)): i for i, (s, m) in enumerate(
        zip(ds["fit_state"].values, ds["fit_wall_friction"].values))}


def markdown(ds):
    """The report: the fit per state and wall friction, the columns, whether the apparent
    mass saturates and whether K is one number (Janssen's assumption)."""
    side = float(ds.attrs["side"])
    mu_p = float(ds.attrs["particle_friction"])
    fits = _fits(ds)
    states = list(dict.fromkeys(s for s, _ in fits))
    v = {k: ds[k].values for k in ds.variables}
    lines = [
        "# Janssen columns",
        "",
        f"Square columns of side D = {side:g} m filled to several heights with particles of "
        f"friction μ = {mu_p:g} (and a floor of that friction), settled as the settle stage "
        "does, with lateral walls of friction μ_w. Each column is measured as settled and "
        "while its bottom is lowered slowly, which makes the grains slide down the walls and "
        "mobilises the wall friction (Janssen's assumption). Janssen: the bottom carries "
        "W = ρ_b g A λ (1 − exp(−H/λ)), λ = D/(4 μ_w K); fitted in masses, "
        "M_app = m_s (1 − exp(−M/m_s)) with m_s = ρ_b A λ, and K from the columns' bulk "
        "density ρ_b.",
        "",
        "## The fits",
        "",
        "| columns | μ_w | m_s (kg) | λ (m) | K | largest misfit | ρ_b (kg/m³) "
        "| mobilised wall friction f | K/f |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for (state, mu), i in fits.items():
        f = float(v["fit_mobilised_friction"][i])
        lines.append(
            f"| {state} | {mu:g} | {_pm(v['saturation_mass'][i], v['saturation_mass_se'][i])} "
            f"| {_pm(v['janssen_length'][i], v['janssen_length_se'][i])} "
            f"| {_pm(v['k_ratio'][i], v['k_ratio_se'][i])} "
            f"| {100 * v['fit_misfit'][i]:.2g} % | {v['fit_bulk_density'][i]:.1f} "
            f"| {f:.2f} | {v['k_ratio'][i] / f:.3g} |")
    lines += ["", "## The columns", "",
              "| μ_w | H (D) | N | H (m) | M (kg) | W_bottom/g settled (kg) | lowered (kg) "
              "| lowered W_bottom/W | saturation 1 − exp(−M/m_s), lowered "
              "| lateral + bottom over W, settled | mobilised friction: settled, lowered |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    order = np.lexsort((v["nominal_height"], v["wall_friction"]))
    first = states[0]
    for c in order:
        mu = float(v["wall_friction"][c])
        m, w = v["filled_mass"][c], v["column_weight"][c]
        lines.append(
            f"| {mu:g} | {v['nominal_height'][c]:g} | {int(v['n_particles'][c])} "
            f"| {v['fill_height'][c]:.3f} | {m:.2f} | {v['bottom_force'][c] * m / w:.2f} "
            f"| {v['bottom_force_lowered'][c] * m / w:.2f} "
            f"| {v['bottom_force_lowered'][c] / w:.3f} "
            f"| {saturation_fraction(m, v['saturation_mass'][fits[(first, mu)]]):.3f} "
            f"| {(v['bottom_force'][c] + v['lateral_force'][c]) / w:.4f} "
            f"| {v['mobilised_friction'][c]:.2f}, {v['mobilised_friction_lowered'][c]:.2f} |")
    lines += ["", "## Reading", ""]
    for mu in sorted({mu for _, mu in fits}):
        i = fits[(first, mu)]
        c = order[v["wall_friction"][order] == mu][-1]
        m = float(v["filled_mass"][c])
        app = float(v["bottom_force_lowered"][c] * m / v["column_weight"][c])
        lines.append(
            f"- μ_w = {mu:g}, bottom lowered: the tallest column "
            f"({v['nominal_height'][c]:g} D) holds {m / v['saturation_mass'][i]:.2f} saturation "
            f"masses, and its bottom carries {app:.1f} kg, "
            f"{100 * app / v['saturation_mass'][i]:.0f} % "
            f"of m_s = {v['saturation_mass'][i]:.1f} kg and {100 * app / m:.0f} % of its fill.")
    for state in states:
        spread, z = k_drift(ds, state)
        if not math.isfinite(z):
            lines.append(f"- {state}: one wall friction only, so whether K is the same across "
                         "μ_w is not tested.")
            continue
        verdict = ("within 2 standard errors of each other: Janssen's single K holds"
                   if z <= 2.0 else f"apart by up to {z:.1f} standard errors: K depends on μ_w")
        lines.append(f"- {state}: K ranges over {100 * spread:.0f} % of its mean across μ_w, "
                     f"{verdict}.")
    lines += [
        "- The fit measures f K, f the mobilised fraction of the wall friction (Janssen "
        "takes f = 1); K/f estimates the stress ratio itself.",
        "",
    ]
    return "\n".join(lines)
