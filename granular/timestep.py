"""Contact time scales, the ``auto`` time step and the stability bound of each integrator.

Units: SI (s, m, kg, N/m). Stiffnesses are those of the contact law in :mod:`granular.contact`:
``k_n = kn_coef R_ij`` (Hooke), ``dF/dh = 1.5 kn_coef sqrt(R_ij h)`` (Hertz), and the
tangential ``k_t = kt_coef sqrt(R_ij h)``, with ``kn_coef = (2/3) E/(1-nu^2)`` and
``kt_coef = (8/3) G/(2-nu)`` (DESIGN.md, "Physics").

The stability bound is derived, not quoted: for each contact mode (normal; tangential with the
sphere's rolling inertia) the one-step map of the scheme applied to ``x'' = -w^2 x - 2 zeta w x'``
is built as a matrix and its spectral radius kept <= 1 (:func:`stability_limit`). This gives
the Gear-5 values of REFERENCE.md (w dt ~ 0.31 undamped, ~0.5 at zeta = 0.1) and 2 for
undamped velocity Verlet. The stiffest single contact sets the bound; dense packings lower it
somewhat (Otsubo et al. 2017), which the ``auto`` fraction leaves room for.
"""

from dataclasses import dataclass
from functools import lru_cache
from math import comb, pi, sqrt

import numpy as np

GEAR5_CORRECTOR = (3.0 / 16.0, 251.0 / 360.0, 1.0, 11.0 / 18.0, 1.0 / 6.0, 1.0 / 60.0)
"""Gear's corrector for a 2nd-order equation with velocity-dependent forces (Allen & Tildesley, App. E)."""


class TimeStepError(ValueError):
    """An explicit time step above the stability bound."""


def law_coefficients(material):
    """``(kn_coef, kt_coef)`` in Pa: ``(2/3) E/(1-nu^2)`` and ``(8/3) G/(2-nu)`` (Eq. 5)."""
    nu = material.poisson_ratio
    return (2.0 / 3.0 * material.youngs_modulus / (1.0 - nu * nu),
            8.0 / 3.0 * material.shear_modulus / (2.0 - nu))


def _one_step_matrix(scheme, w, zeta):
    """Matrix of one step of ``scheme`` for ``x'' = -w^2 x - 2 zeta w x'`` with dt = 1."""
    if scheme == "gear5":
        # scaled state y_k = dt^k x^(k)/k!; predictor = Pascal triangle
        p = np.array([[comb(j, i) if j >= i else 0 for j in range(6)] for i in range(6)], float)
        e = np.zeros(6)
        e[0], e[1], e[2] = -0.5 * w * w, -zeta * w, -1.0   # Delta = a(pred)/2 - y2(pred)
        return (np.eye(6) + np.outer(GEAR5_CORRECTOR, e)) @ p
    if scheme == "verlet":
        # state (x, v, a): v_h = v + a/2, x' = x + v_h, a' = f(x', v_h), v' = v_h + a'/2
        vh = np.array([0.0, 1.0, 0.5])
        x1 = np.array([1.0, 1.0, 0.5])
        a1 = -w * w * x1 - 2.0 * zeta * w * vh
        return np.array([x1, vh + 0.5 * a1, a1])
    raise ValueError(f"unknown integrator scheme {scheme!r}")


@lru_cache(maxsize=256)
def stability_limit(scheme, zeta):
    """Largest ``w dt`` for which ``scheme`` is stable on a damped oscillator of ratio ``zeta``."""
    def stable(w):
        return np.abs(np.linalg.eigvals(_one_step_matrix(scheme, w, zeta))).max() <= 1.0 + 1e-12
    lo, w = 0.0, 1e-3
    while stable(w) and w < 10.0:
        lo, w = w, w * 1.05
    hi = w
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


@dataclass(frozen=True)
class TimeScales:
    """The stiffest contact of a scene and what follows for the time step (s)."""
    contact_period: float      # shortest contact duration t_c (s)
    omega_normal: float        # fastest normal angular frequency (rad/s)
    omega_tangential: float    # fastest tangential one, with rolling inertia (rad/s)
    bound: float               # largest stable dt of the chosen scheme (s)
    impact_velocity: float     # speed used for the Hertz estimates (m/s)


def impact_velocity(scene, position, velocity, radius):
    """Largest expected impact speed (m/s): the scene's value, else an estimate.

    Estimate: twice the largest initial speed plus free fall over the height span of the
    particles, at least 0.1 m/s.
    """
    if scene.integrator.max_impact_velocity is not None:
        return float(scene.integrator.max_impact_velocity)
    g = float(np.linalg.norm(scene.gravity))
    span = float(position[:, 2].max() - position[:, 2].min() + radius.max()) if len(radius) else 0.0
    v0 = float(np.sqrt((velocity ** 2).sum(axis=1)).max()) if len(radius) else 0.0
    return max(2.0 * v0 + sqrt(2.0 * g * span), 0.1)


def time_scales(scene, position, velocity, radius, mass):
    """Contact period, frequencies and the stability bound of a scene's particles."""
    kn_coef, kt_coef = law_coefficients(scene.material)
    hertz = scene.contact.alpha == 1.5
    v_imp = impact_velocity(scene, position, velocity, radius)
    # m_ij/R_ij of any pair is a weighted mean of the partners' m/R, so the particle with the
    # smallest m/R sets the stiffest contact: against a wall (m_ij = m, R_ij = R) or against
    # its twin (m/2, R/2). Both are equal for Hooke; for Hertz the twin is the faster one.
    i = int(np.argmin(mass / radius))
    m0, r0 = float(mass[i]), float(radius[i])
    h_ref = scene.guard.max_overlap_fraction * r0    # the largest overlap a run may reach
    t_c, w_n = np.inf, 0.0
    for m, r in ((m0, r0), (0.5 * m0, 0.5 * r0)):
        if hertz:
            estar = 0.75 * kn_coef
            h_imp = (5.0 * m * v_imp ** 2 / (4.0 * kn_coef * sqrt(r))) ** 0.4
            t_c = min(t_c, 2.87 * (m * m / (r * estar * estar * v_imp)) ** 0.2)
            w_n = max(w_n, sqrt(1.5 * kn_coef * sqrt(r * max(h_ref, h_imp)) / m))
        else:
            w = sqrt(kn_coef * r / m)
            damp = 0.5 * scene.contact.damping_normal
            t_c = min(t_c, pi / sqrt(max(w * w - damp * damp, 1e-300)))
            w_n = max(w_n, w)
    # tangential: the twin pair, each sphere free to roll: 1/m_eff = 2 (1/m + R^2/I) = 7/m
    w_t = sqrt(7.0 * kt_coef * sqrt(0.5 * r0 * h_ref) / m0) if scene.frictional else 0.0
    scheme = scene.integrator.scheme
    bound = stability_limit(scheme, round(min(0.5 * scene.contact.damping_normal / w_n, 5.0), 6)) / w_n
    if w_t > 0.0:
        zeta_t = round(min(0.5 * scene.contact.damping_tangential / w_t, 5.0), 6)
        bound = min(bound, stability_limit(scheme, zeta_t) / w_t)
    return TimeScales(t_c, w_n, w_t, bound, v_imp)


def choose_dt(scene, position, velocity, radius, mass):
    """The time step (s) of a run: ``dt_fraction`` of the contact period for ``auto``, an
    explicit value only below the stability bound. Returns ``(dt, TimeScales)``."""
    ts = time_scales(scene, position, velocity, radius, mass)
    dt = scene.integrator.dt
    if dt == "auto":
        return min(scene.integrator.dt_fraction * ts.contact_period, 0.5 * ts.bound), ts
    if dt >= ts.bound:
        raise TimeStepError(
            f"scene key 'integrator.dt' = {dt:g} s is not allowed: the {scene.integrator.scheme} "
            f"stability bound of this scene is {ts.bound:.4g} s (stiffest contact: "
            f"w_n = {ts.omega_normal:.4g} rad/s, w_t = {ts.omega_tangential:.4g} rad/s, "
            f"contact period {ts.contact_period:.4g} s); use a dt below it, e.g. "
            f"{scene.integrator.dt_fraction * ts.contact_period:.3g} s, or dt: auto")
    return float(dt), ts
