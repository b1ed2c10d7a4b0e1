"""The study's row datasets and its summary: the observed order of each quantity (the slope of
log error against log dt over the asymptotic range ``dt_fraction <= FIT_MAX_FRACTION``), the
error at each scheme's default ``dt_fraction`` and the largest ``dt_fraction`` that keeps a
quantity within a target accuracy; the figure and the table are drawn from the summary
dataset only (:func:`granular.plots.studies.error_vs_runtime`, :mod:`.report`).

Units: errors relative (1), fractions of the contact period (1), run times s.
"""

import numpy as np
import xarray as xr

from ...analysis.tables import summary as ensemble_summary
from ...io import datasets
from ...io.variables import ANALYTIC_FITS, ANALYTIC_ROWS, variable
from ...model.timestep import DEFAULT_DT_FRACTION
from .cases import LIMIT_FRACTION, QUANTITIES, SCHEMES

FIT_MAX_FRACTION = 0.02
"""The observed order is fitted on the steps up to this fraction of the contact period."""
ROUNDOFF = 1e-11
"""Errors below this are round-off: left out of the fits, drawn at this floor."""
TARGET = 0.005
"""The accuracy the recommended time step is sized for (0.5 %)."""
OBSERVED_ORDERS = {
    ("hooke", "restitution", "gear5"): 2.0, ("hooke", "contact_time", "gear5"): 3.2,
    ("hooke", "restitution", "verlet"): 1.0, ("hooke", "contact_time", "verlet"): 1.0,
    ("hertz", "contact_time", "gear5"): 2.5, ("hertz", "peak_overlap", "gear5"): 2.5,
    ("hertz", "rebound_speed", "gear5"): 2.5, ("hertz", "contact_time", "verlet"): 2.0,
    ("hertz", "peak_overlap", "verlet"): 2.0, ("hertz", "rebound_speed", "verlet"): 2.5,
}
"""The orders the study observes (results/studies/error_vs_runtime.md), which the tests
check on a few time steps. Gear-5 is not of 5th order here: the dashpot force jumps at
contact onset (Hooke, order 2 in e) and the Hertz force h^1.5 is not smooth at h = 0 (order
2.5); Verlet's damping with half-step velocities makes it first order on the damped impact
(Danby et al. 2013). The sliding case is exact for both (constant forces while sliding; the
angular momentum about the contact point, which fixes v_f, is conserved by both schemes)."""

CRITICAL = ("restitution", "contact_time", "sigma33")
"""The quantities the recommended time step must keep within TARGET: the Hooke restitution, the
contact time and the compaction's sigma_33, those ``dt: auto``'s default fractions are chosen
for (docs/physics.md, "Time step")."""


def rows_dataset(rows):
    """An ``xarray.Dataset`` over the dimension ``run`` of the study's row dicts."""
    data = {}
    for k in ANALYTIC_ROWS:
        values = [r.get(k, np.nan) for r in rows]
        arr = np.array(values, dtype=object if isinstance(values[0], str) else
                       (np.int8 if k == "stable" else float))
        data[k] = variable(k, arr, dims=("run",), dataset="analytic")
    return xr.Dataset(data)


def _loglog_at(f, e, x):
    """Error at fraction ``x`` interpolated log-log between the rows ``f``, ``e``."""
    ok = np.isfinite(e) & (e > 0)
    f, e = f[ok], np.maximum(e[ok], ROUNDOFF)
    if not len(f):
        return np.nan
    order = np.argsort(f)
    return float(np.exp(np.interp(np.log(x), np.log(f[order]), np.log(e[order]))))


def fit_order(fraction, error, max_fraction=FIT_MAX_FRACTION):
    """Observed order p (slope of log error against log dt) over the stable rows with
    ``fraction <= max_fraction`` and an error above ROUNDOFF; NaN when fewer than two rows
    qualify (errors at round-off: the scheme is exact there). Returns ``(p, log C, n)``
    with ``error ~ C fraction^p``."""
    fraction, error = np.asarray(fraction, float), np.asarray(error, float)
    ok = (fraction <= max_fraction * (1 + 1e-6)) & np.isfinite(error) & (error > ROUNDOFF)
    if ok.sum() < 2:
        return np.nan, np.nan, int(ok.sum())
    p, c = np.polyfit(np.log(fraction[ok]), np.log(error[ok]), 1)
    return float(p), float(c), int(ok.sum())


def largest_fraction_within(fraction, error, stable, target=TARGET):
    """The largest tested fraction at which this and every smaller tested fraction ran
    stably with an error <= target (NaN if even the smallest fails)."""
    best = np.nan
    for f, e, s in sorted(zip(fraction, error, stable)):
        if not s or not e <= target:
            break
        best = f
    return best


def summarise(datasets_in, target=TARGET, defaults=None):
    """The study's summary dataset from the row datasets of :func:`rows_dataset`
    (concatenated along ``run``): a ``fit`` dimension with each (case, quantity, scheme)'s
    observed order, error at the scheme's default fraction (``defaults``, scheme -> fraction;
    :data:`granular.model.timestep.DEFAULT_DT_FRACTION`) and largest fraction within ``target``;
    and ``recommended_dt_fraction(scheme)``: the smallest such fraction over the CRITICAL
    quantities, with the quantity that sets it."""
    defaults = dict(DEFAULT_DT_FRACTION if defaults is None else defaults)
    rows = datasets.concat([d[list(ANALYTIC_ROWS)] for d in datasets_in], "run")
    refs = [d["reference_difference"] for d in datasets_in if "reference_difference" in d]
    case, qty, sch = (rows[k].values.astype(str) for k in ("case", "quantity", "scheme"))
    fits = []
    for key in dict.fromkeys(zip(case, qty, sch)):
        sel = (case == key[0]) & (qty == key[1]) & (sch == key[2])
        f, e, s = (rows[k].values[sel] for k in ("dt_fraction", "error", "stable"))
        st = s.astype(bool)
        p, logc, n = fit_order(f[st], e[st])
        within = largest_fraction_within(f, e, s, target)
        fit_f = (float(np.exp((np.log(target) - logc) / p)) if np.isfinite(p) and p > 0
                 else np.nan)
        fits.append(dict(fit_case=key[0], fit_quantity=key[1], fit_scheme=key[2], order=p,
                         order_points=n,
                         error_at_default=_loglog_at(f[st], e[st], defaults[key[2]]),
                         fraction_within_target=within, fraction_from_fit=fit_f,
                         largest_stable_fraction=float(f[st].max()) if st.any() else np.nan,
                         exact_to_roundoff=int(bool(st.any()) and bool(np.all(e[st] <= ROUNDOFF)))))
    out = rows.copy()
    settings = dict(target=target, roundoff=ROUNDOFF, fit_max_fraction=FIT_MAX_FRACTION,
                    critical=", ".join(CRITICAL))      # the settings the long names state
    for k in ANALYTIC_FITS:
        values = [r[k] for r in fits]
        arr = np.array(values, dtype=object if isinstance(values[0], str) else float)
        out[k] = variable(k, arr, dataset="analytic", **settings)
    schemes = sorted(set(sch), key=lambda s: SCHEMES.index(s) if s in SCHEMES else 99)
    rec, limit = [], []
    for scheme in schemes:
        cand = [(r["fraction_within_target"], f'{r["fit_case"]}/{r["fit_quantity"]}')
                for r in fits if r["fit_scheme"] == scheme and r["fit_quantity"] in CRITICAL]
        cand = [c if np.isfinite(c[0]) else (0.0, c[1]) for c in cand]
        best = min(cand) if cand else (np.nan, "")
        rec.append(best[0])
        limit.append(best[1])
    out = out.assign_coords(scheme_name=("scheme_name", np.array(schemes, dtype=object)))
    out["recommended_dt_fraction"] = variable("recommended_dt_fraction", np.array(rec, float),
                                              **settings)
    out["recommendation_set_by"] = variable("recommendation_set_by",
                                            np.array(limit, dtype=object))
    if refs:
        out["reference_difference"] = xr.concat(refs, dim="compaction_case")
    out["default_dt_fraction"] = variable("default_dt_fraction",
                                          np.array([defaults[s] for s in schemes], float))
    out.attrs.update(target_accuracy=target, roundoff=ROUNDOFF, fit_max_fraction=FIT_MAX_FRACTION,
                     limit_fraction=LIMIT_FRACTION)   # what the figure and table say of the runs
    return out


def defaults_of(summary):
    """scheme -> default dt_fraction of a summary dataset."""
    return dict(zip(summary["scheme_name"].values.astype(str),
                    summary["default_dt_fraction"].values.astype(float)))


def compaction_dataset(rows, between):
    """Row dataset of the compaction study with ``reference_difference(compaction_case,
    compaction_quantity)``: ``between`` maps a case to the difference of its two schemes'
    reference runs (:func:`compaction_errors`)."""
    ds = rows_dataset(rows)
    cases = list(between)
    qs = list(QUANTITIES["compaction"])
    ds["reference_difference"] = variable(
        "reference_difference",
        np.array([[between[c].get(q, np.nan) for q in qs] for c in cases], float))
    return ds.assign_coords(compaction_case=np.array(cases, dtype=object),
                            compaction_quantity=np.array(qs, dtype=object))


def with_spread(summary, ensemble, cases):
    """``summary`` with σ33's statistical spread beside its discretisation error: for each
    compaction case of ``cases`` (case -> scene of the table's ensemble dataset ``ensemble``),
    ``spread_sigma33_mean`` and ``spread_sigma33_std`` (Pa, Eq. 1's σ33 at t = 1 s over the
    scene's seeds, std with ddof 1), ``spread_members`` and ``spread_relative`` = std/|mean|
    (1), over the dimension ``spread_case``."""
    names = [c for c in cases if cases[c] in ensemble["scene"].values.astype(str)]
    stats = [ensemble_summary(ensemble["eq1_zz"].sel(scene=cases[c]).values) for c in names]
    mean = np.array([s["mean"] for s in stats])
    std = np.array([s["std"] for s in stats])
    out = summary.assign_coords(spread_case=np.array(names, dtype=object))
    out["spread_scene"] = variable("spread_scene", np.array([cases[c] for c in names],
                                                            dtype=object))
    out["spread_members"] = variable("spread_members", np.array([s["n"] for s in stats]))
    out["spread_sigma33_mean"] = variable("spread_sigma33_mean", mean)
    out["spread_sigma33_std"] = variable("spread_sigma33_std", std)
    out["spread_relative"] = variable("spread_relative", std / np.abs(mean))
    return out
