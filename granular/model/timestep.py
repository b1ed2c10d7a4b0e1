"""Contact time scales, the ``auto`` time step and the stability bound of each integrator.

Units: SI (s, m, kg, N/m). Stiffnesses are those of the contact law in :mod:`granular.engine.contact`:
``k_n = kn_coef R_ij`` (Hooke), ``dF/dh = 1.5 kn_coef sqrt(R_ij h)`` (Hertz), and the
tangential ``k_t = kt_coef sqrt(R_ij h)``, with ``kn_coef = (2/3) E/(1-nu^2)`` and
``kt_coef = (8/3) G/(2-nu)`` (docs/physics.md, "Contact law").

The stability bound is derived, not quoted: for each contact mode (normal; tangential with the
sphere's rolling inertia) the one-step map of the scheme applied to ``x'' = -w^2 x - 2 zeta w x'``
is built as a matrix and its spectral radius kept <= 1 (:func:`stability_limit`). This gives
the Gear-5 values of docs/formulas.md, "Gear-5" (w dt ~ 0.31 undamped, ~0.5 at zeta = 0.1) and 2 for
undamped velocity Verlet. The stiffest single contact sets the bound of an explicit dt
(above it a run is certainly unstable). A dense packing lowers it (Otsubo et al. 2017): a
particle pressed by Z contacts whose partners move against it feels Z springs and Z dashpots,
so the fastest collective mode has ``w^2`` and damping rate Z times a single contact's
(Gershgorin's bound on the packing's stiffness and damping matrices), i.e. frequency
``sqrt(Z) w`` and damping ratio ``sqrt(Z) zeta``. ``dt: auto`` keeps below that
:attr:`TimeScales.packing_bound` with ``Z =`` :data:`COORDINATION`; it matters most for
heavily damped contacts, whose rates add (for large ``zeta`` Gear-5 needs ``gamma dt < 0.163``
on the packing's summed rate, not on one contact's).
"""

from dataclasses import dataclass
from functools import lru_cache
from math import comb, pi, sqrt

import numpy as np

GEAR5_CORRECTOR = (3.0 / 16.0, 251.0 / 360.0, 1.0, 11.0 / 18.0, 1.0 / 6.0, 1.0 / 60.0)
"""Gear's corrector for a 2nd-order equation with velocity-dependent forces (Allen & Tildesley, App. E)."""


COORDINATION = 6
"""Contacts per particle of the packing bound: the isostatic coordination of frictionless
spheres, about that of the settled packings here (3.3 contacts a particle counted once, i.e.
6.6 a particle). With 6 the bound sits just above 0.04 of the contact period for the paper's
damping, where the paper compaction of ``results/studies/error_vs_runtime.md`` is stable; it
goes unstable at about twice that."""

DEFAULT_DT_FRACTION = {"gear5": 0.04, "verlet": 0.01}
"""``integrator.dt_fraction`` when the scene leaves it out (null): the study's recommendation
(``results/studies/error_vs_runtime.md``): the largest tested fraction of the contact period
that keeps the Hooke restitution, the contact time and the compaction's sigma_33 within 0.5 %
of the closed form or the converged run, for each scheme (Gear-5 is second-order and
more accurate at equal dt on the smooth Hooke case; Verlet's restitution error is first
order in dt)."""


def default_dt_fraction(scheme):
    """:data:`DEFAULT_DT_FRACTION` of ``scheme`` ('gear5' or 'verlet')."""
    try:
        return DEFAULT_DT_FRACTION[scheme]
    except KeyError:
        raise ValueError(f"unknown integrator scheme {scheme!r}; expected one of "
                         f"{', '.join(DEFAULT_DT_FRACTION)}") from None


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
    # the limit falls like 1/zeta for heavy damping: start far below any (1e-3 / (1 + zeta))
    lo, w = 0.0, 1e-3 / (1.0 + zeta)
    if not stable(w):
        raise ValueError(f"{scheme} is unstable for w dt = {w:.3g} at damping ratio {zeta:g}")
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
    bound: float               # largest stable dt of the chosen scheme, one contact (s)
    impact_velocity: float     # speed used for the Hertz estimates (m/s)
    packing_bound: float       # the same for a packing of COORDINATION contacts (s)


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
    c = scene.contact
    bound = _bound(scheme, w_n, c.damping_normal, w_t, c.damping_tangential, 1)
    packing = _bound(scheme, w_n, c.damping_normal, w_t, c.damping_tangential, COORDINATION)
    return TimeScales(t_c, w_n, w_t, bound, v_imp, packing)


def _bound(scheme, w_n, gamma_n, w_t, gamma_t, z):
    """Largest stable dt (s) for the normal mode (w_n, gamma_n) and the tangential one (w_t,
    gamma_t; none when w_t is 0) of ``z`` contacts acting together: frequency ``sqrt(z) w``,
    damping rate ``z gamma`` (the module docstring)."""
    bound = np.inf
    for w, gamma in ((w_n, gamma_n), (w_t, gamma_t)):
        if w > 0.0:
            w_z = sqrt(z) * w
            # rounded so that the cache sees few distinct ratios (changes the bound < 1e-6)
            bound = min(bound, stability_limit(scheme, round(0.5 * z * gamma / w_z, 6)) / w_z)
    return bound


def auto_dt(scene, ts):
    """The ``auto`` time step (s): ``integrator.dt_fraction`` (or the scheme's default) of the
    contact period, at most the packing bound."""
    return min(scene.integrator.auto_fraction * ts.contact_period, ts.packing_bound)


def choose_dt(scene, position, velocity, radius, mass):
    """The time step (s) of a run: :func:`auto_dt` for ``auto``, an explicit value only below
    the single-contact stability bound. Returns ``(dt, TimeScales)``."""
    ts = time_scales(scene, position, velocity, radius, mass)
    dt = scene.integrator.dt
    if dt == "auto":
        return auto_dt(scene, ts), ts
    if dt >= ts.bound:
        raise TimeStepError(
            f"scene key 'integrator.dt' = {dt:g} s is not allowed: the {scene.integrator.scheme} "
            f"stability bound of this scene is {ts.bound:.4g} s (stiffest contact: "
            f"w_n = {ts.omega_normal:.4g} rad/s, w_t = {ts.omega_tangential:.4g} rad/s, "
            f"contact period {ts.contact_period:.4g} s); use a dt below it, e.g. "
            f"{auto_dt(scene, ts):.3g} s (what dt: auto gives)")
    return float(dt), ts
