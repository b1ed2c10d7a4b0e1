"""The box fit's dataset: every member's table quantities per box, scene and seed; per
observable (a scene's quantity that the paper reports) a linear model of the members over
the box's log area and log aspect; the box that brings the models nearest the paper's values,
with its uncertainty and the verdict on whether the evidence is clear.

Units: quantities SI (:data:`granular.analysis.quantities.QUANTITIES`); areas m2, sides m,
aspects (Lx/Ly) 1; residuals in units of each observable's spread s_k (1).

The model of observable k over the members i of every box (``x = ln(A/A_0)``,
``y = ln(a/a_0)``, today's box ``(A_0, a_0)`` at the origin)::

    q_ki = b_k0 + b_k1 x_i + b_k2 y_i + e_ki,   e_ki ~ N(0, sigma_k^2)

by ordinary least squares over the members (:func:`regress`): ``sigma_k`` is the members'
spread about the model (pooled over the boxes) and ``Cov(b_k)`` the coefficients'. The paper's
table is one packing, so its value scatters about the model by one packing's spread, to which
the model's own error at the box adds (:func:`spread`)::

    s_k(x, y)^2 = sigma_k^2 + f^T Cov(b_k) f,    f = (1, x, y)

The fit minimises ``chi2 = sum_k ((b_k . f - p_k)/s_k)^2`` over ``(x, y)`` (:func:`fit_box`),
within the grid's span and as much again on each side;
its covariance is the Gauss-Newton one at the minimum, ``(J^T J)^-1`` with
``J_kj = d((b_k . f)/s_k)/d(x, y)_j``, the Delta chi2 = 1 ellipse of a model this close to
linear. The observables are treated as independent (their members' correlations are in the
dataset, ``residual_correlation``).
"""

import numpy as np
import xarray as xr
from scipy import optimize, stats

from ...analysis.quantities import QUANTITIES
from ...io.variables import variables

COEFFICIENTS = ("intercept", "ln_area", "ln_aspect")
"""The model's terms: 1, x = ln(A/A_0), y = ln(a/a_0)."""
PARAMETERS = ("ln_area", "ln_aspect")
"""The fitted box, relative to today's: x and y."""
AT = ("today", "fitted")
"""The two boxes the models are evaluated at."""
DELTA_CHI2_CLEAR = 11.83
"""Today's box is excluded when its chi2 exceeds the best's by this much (3 sigma, 2
parameters: P = 0.0027)."""
P_CONSISTENT = 0.05
"""The observables agree on one box when P(chi2 >= chi2_min) for the fit's degrees of freedom
is at least this."""
EXPECTED_AREA_ELASTICITY = {"vertical_strain": 1.0, "eq1_zz": -1.0}
"""d ln|q| / d ln A at a fixed solid fraction: the strain is -travel/H, H = V_solid/(phi A);
sigma_33 is about the weight over the area."""
MAP_POINTS = 81
"""Points of the chi2 map along each axis."""


def box_of(lx, ly):
    """``(area, aspect)`` of sides ``lx``, ``ly`` (m): m2 and Lx/Ly."""
    return lx * ly, lx / ly


def sides(area, aspect):
    """``(Lx, Ly)`` (m) of ``area`` (m2) and ``aspect`` (Lx/Ly)."""
    return float(np.sqrt(area * aspect)), float(np.sqrt(area / aspect))


def regress(x, y, values):
    """The least-squares model ``values = b0 + b1 x + b2 y`` over the finite values:
    ``(b, cov, sigma, dof)``, ``sigma`` the residuals' standard deviation (dof = n - 3) and
    ``cov`` the coefficients' covariance; NaN where fewer than 4 values or the points do not
    span the plane."""
    x, y, v = (np.asarray(a, float) for a in (x, y, values))
    ok = np.isfinite(v)
    X = np.column_stack([np.ones(ok.sum()), x[ok], y[ok]])
    dof = int(ok.sum()) - 3
    nan = (np.full(3, np.nan), np.full((3, 3), np.nan), np.nan, max(dof, 0))
    if dof < 1 or np.linalg.matrix_rank(X) < 3:
        return nan
    b, *_ = np.linalg.lstsq(X, v[ok], rcond=None)
    sigma2 = float(((v[ok] - X @ b) ** 2).sum()) / dof
    return b, sigma2 * np.linalg.inv(X.T @ X), float(np.sqrt(sigma2)), dof


def predict(b, cov, theta):
    """The model's mean and its standard error at ``theta = (x, y)`` (floats, or arrays of
    x and y alike)."""
    x, y = (np.asarray(t, float) for t in theta)
    f = (np.ones_like(x), x, y)
    mean = sum(b[i] * f[i] for i in range(3))
    var = sum(cov[i, j] * f[i] * f[j] for i in range(3) for j in range(3))
    return mean, np.sqrt(np.maximum(var, 0.0))


def spread(sigma, cov, theta):
    """s_k at ``theta``: one packing's spread and the model's error, in quadrature."""
    return np.hypot(sigma, predict(np.zeros(3), cov, theta)[1])


def residuals(models, paper, theta):
    """``(model - paper)/s_k`` of every observable at ``theta`` (along the first axis);
    ``models`` are ``(b, cov, sigma)`` each."""
    return np.array([(predict(b, c, theta)[0] - p) / spread(s, c, theta)
                     for (b, c, s), p in zip(models, paper)])


def fit_box(models, paper, bounds):
    """The box ``theta = (x, y)`` minimising chi2 of ``models`` (``(b, cov, sigma)`` each)
    against the paper's values ``paper`` within ``bounds`` (``(lower, upper)`` of x and y: the
    model's error grows away from the grid, so that an unbounded search could lower chi2
    by running off): a dict of ``theta``, ``cov`` (Gauss-Newton, ``(J^T J)^-1``), ``chi2``,
    ``dof`` (observables - 2), ``p_value``, ``chi2_today`` (at theta = 0) and
    ``delta_chi2``."""
    paper = np.asarray(paper, float)
    res = optimize.least_squares(lambda t: residuals(models, paper, t), np.zeros(2),
                                 bounds=bounds, method="trf", xtol=1e-14, ftol=1e-14,
                                 gtol=1e-14)
    theta = res.x
    J = res.jac
    cov = np.linalg.inv(J.T @ J)
    chi2 = float((residuals(models, paper, theta) ** 2).sum())
    dof = len(paper) - 2
    today = float((residuals(models, paper, np.zeros(2)) ** 2).sum())
    p = float(stats.chi2.sf(chi2, dof)) if dof > 0 else np.nan
    return {"theta": theta, "cov": cov, "chi2": chi2, "dof": dof, "p_value": p,
            "chi2_today": today, "delta_chi2": today - chi2}


def verdict(fit, inside):
    """``(clear, reasons)``: the evidence for the fitted box is clear when the observables
    agree on one box (:data:`P_CONSISTENT`), today's box is excluded
    (:data:`DELTA_CHI2_CLEAR`) and the fit lies inside the grid (``inside``); ``reasons``
    says which of these fail (empty when clear)."""
    reasons = []
    if not (fit["p_value"] >= P_CONSISTENT):
        reasons.append(f"the observables do not agree on one box (chi2 = {fit['chi2']:.1f} "
                       f"for {fit['dof']} degrees of freedom, P = {fit['p_value']:.2g} "
                       f"< {P_CONSISTENT:g})")
    if not (fit["delta_chi2"] >= DELTA_CHI2_CLEAR):
        reasons.append(f"today's box is not excluded (its chi2 exceeds the best's by "
                       f"{fit['delta_chi2']:.1f} < {DELTA_CHI2_CLEAR:g})")
    if not inside:
        reasons.append("the fitted box lies outside the grid of boxes run (an extrapolation)")
    return not reasons, reasons


def _values(values, names, scenes, quantities):
    seeds = sorted({k[2] for k in values})
    grids = {q.name: np.full((len(names), len(scenes), len(seeds)), np.nan) for q in quantities}
    for (box, scene, seed), got in values.items():
        at = (names.index(box), scenes.index(scene), seeds.index(seed))
        for q in quantities:
            grids[q.name][at] = got.get(q.name, np.nan)
    return seeds, grids


def box_fit_dataset(values, boxes, today, paper, fitted):
    """The study's dataset. ``values[(box, scene, seed)]``: a member's quantities (a dict of
    :func:`granular.analysis.tables.quantities`); ``boxes``: box label -> ``(Lx, Ly)`` (m),
    today's box ``today`` among them; ``paper[(scene, quantity)]``: the paper's value (SI),
    NaN where it gives none; ``fitted``: the quantities fitted. An observable is a scene and
    a fitted quantity with a paper value."""
    names = [today] + [b for b in boxes if b != today]
    scenes = list(dict.fromkeys(k[1] for k in values))
    seeds, grids = _values(values, names, scenes, QUANTITIES)
    area0, aspect0 = box_of(*boxes[today])
    geo = np.array([box_of(*boxes[b]) for b in names])
    bx, by = np.log(geo[:, 0] / area0), np.log(geo[:, 1] / aspect0)
    obs = [(s, q) for s in scenes for q in fitted if np.isfinite(paper.get((s, q), np.nan))]
    nobs, shape = len(obs), (len(names), len(seeds))
    X = np.broadcast_to(bx[:, None], shape).ravel()
    Y = np.broadcast_to(by[:, None], shape).ravel()
    coef, ccov = np.full((nobs, 3), np.nan), np.full((nobs, 3, 3), np.nan)
    sigma, mdof = np.full(nobs, np.nan), np.zeros(nobs, int)
    lof, lof_dof = np.full(nobs, np.nan), np.zeros(nobs, int)
    models = []
    for k, (s, q) in enumerate(obs):
        v = grids[q][:, scenes.index(s)]
        coef[k], ccov[k], sigma[k], mdof[k] = regress(X, Y, v.ravel())
        models.append((coef[k], ccov[k], sigma[k]))
        # lack of fit: the boxes' means against the model, in their standard errors
        n = np.isfinite(v).sum(axis=1)
        means = np.array([np.nanmean(r) if c else np.nan for r, c in zip(v, n)])
        pred = coef[k, 0] + coef[k, 1] * bx + coef[k, 2] * by
        ran = n > 0
        lof[k] = float((((means - pred)[ran] / (sigma[k] / np.sqrt(n[ran]))) ** 2).sum())
        lof_dof[k] = int(ran.sum()) - 3
    p = np.array([paper[o] for o in obs])
    ok = bool(nobs >= 2 and np.isfinite(coef).all() and np.isfinite(sigma).all())
    # the search and the chi2 map: the grid's span and as much again on each side
    span = [(lo - max(hi - lo, 0.02), hi + max(hi - lo, 0.02))
            for lo, hi in ((bx.min(), bx.max()), (by.min(), by.max()))]
    fit = fit_box(models, p, tuple(zip(*span))) if ok else {
        "theta": np.full(2, np.nan), "cov": np.full((2, 2), np.nan), "chi2": np.nan,
        "dof": nobs - 2, "p_value": np.nan, "chi2_today": np.nan, "delta_chi2": np.nan}
    theta = fit["theta"]
    inside = bool(ok and bx.min() <= theta[0] <= bx.max() and by.min() <= theta[1] <= by.max())
    clear, reasons = verdict(fit, inside) if ok else (False, ["the models could not be fitted"])
    at = [np.zeros(2), theta]
    pred = np.array([[float(predict(b, c, t)[0]) if ok else np.nan for t in at]
                     for b, c, _ in models]).reshape(nobs, 2)
    pred_se = np.array([[float(predict(b, c, t)[1]) if ok else np.nan for t in at]
                        for b, c, _ in models]).reshape(nobs, 2)
    s_at = np.array([[float(spread(sg, c, t)) if ok else np.nan for t in at]
                     for _, c, sg in models]).reshape(nobs, 2)
    resid = (pred - p[:, None]) / s_at
    area, aspect = area0 * np.exp(theta[0]), aspect0 * np.exp(theta[1])
    lx, ly = sides(area, aspect) if ok else (np.nan, np.nan)
    c = fit["cov"]
    # ln Lx = (x + y)/2 + const, ln Ly = (x - y)/2 + const
    se_lnlx = 0.5 * np.sqrt(c[0, 0] + c[1, 1] + 2 * c[0, 1])
    se_lnly = 0.5 * np.sqrt(c[0, 0] + c[1, 1] - 2 * c[0, 1])
    scale = float(np.sqrt(max(1.0, fit["chi2"] / fit["dof"]))) if fit["dof"] > 0 and ok \
        else np.nan
    mx, my = (np.linspace(lo, hi, MAP_POINTS) for lo, hi in span)
    gx, gy = np.meshgrid(mx, my, indexing="ij")
    chi2_map = (residuals(models, p, (gx, gy)) ** 2).sum(axis=0) if ok else \
        np.full(gx.shape, np.nan)
    corr = np.full((len(scenes), len(fitted), len(fitted)), np.nan)
    for i, s in enumerate(scenes):
        res = []
        for q in fitted:
            k = obs.index((s, q)) if (s, q) in obs else None
            v = grids[q][:, i].ravel()
            if k is None:
                b, *_ = regress(X, Y, v)
            else:
                b = coef[k]
            res.append(v - (b[0] + b[1] * X + b[2] * Y))
        res = np.array(res)
        good = np.isfinite(res).all(axis=0)
        if good.sum() > 2:
            with np.errstate(invalid="ignore", divide="ignore"):
                corr[i] = np.corrcoef(res[:, good])
    data = {q.name: grids[q.name] for q in QUANTITIES}
    data.update(
        box_lx=np.array([boxes[b][0] for b in names], float),
        box_ly=np.array([boxes[b][1] for b in names], float),
        box_area=geo[:, 0], box_aspect=geo[:, 1],
        box_today=np.array([b == today for b in names], int), paper=p,
        coefficient_value=coef, coefficient_cov=ccov, member_spread=sigma, model_dof=mdof,
        lack_of_fit=lof, lack_of_fit_dof=lof_dof, prediction=pred, prediction_se=pred_se,
        spread_at=s_at, residual=resid, fit_theta=theta, fit_cov=c,
        chi2_min=fit["chi2"], chi2_today=fit["chi2_today"], delta_chi2=fit["delta_chi2"],
        fit_dof=fit["dof"], p_value=fit["p_value"], scale_factor=scale,
        fitted_area=area, fitted_area_se=area * np.sqrt(c[0, 0]),
        fitted_aspect=aspect, fitted_aspect_se=aspect * np.sqrt(c[1, 1]),
        fitted_lx=lx, fitted_lx_se=lx * se_lnlx, fitted_ly=ly, fitted_ly_se=ly * se_lnly,
        inside_grid=int(inside), clear=int(clear), today_area=area0, today_aspect=aspect0,
        verdict_reasons="; ".join(reasons), chi2_map=chi2_map, residual_correlation=corr)
    ds = xr.Dataset(variables("box_fit", data))
    ds.attrs.update(delta_chi2_clear=DELTA_CHI2_CLEAR, p_consistent=P_CONSISTENT)
    return ds.assign_coords(variables("box_fit", {
        "box": np.array(names, dtype=object), "scene": np.array(scenes, dtype=object),
        "seed": np.array(seeds), "quantity": np.array(list(fitted), dtype=object),
        "quantity_b": np.array(list(fitted), dtype=object),
        "observable": np.array([f"{s}:{q}" for s, q in obs], dtype=object),
        "observable_scene": np.array([s for s, _ in obs], dtype=object),
        "observable_quantity": np.array([q for _, q in obs], dtype=object),
        "coefficient": np.array(COEFFICIENTS, dtype=object),
        "coefficient_b": np.array(COEFFICIENTS, dtype=object),
        "parameter": np.array(PARAMETERS, dtype=object),
        "parameter_b": np.array(PARAMETERS, dtype=object),
        "at": np.array(AT, dtype=object),
        "map_area": area0 * np.exp(mx), "map_aspect": aspect0 * np.exp(my)}))
