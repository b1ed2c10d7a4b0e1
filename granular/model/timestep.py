"""Contact time scales, the ``auto`` time step and the stability bound of each integrator.

Units: SI (s, m, kg, N/m). Stiffnesses are those of the contact law in
:mod:`granular.engine.contact`: ``k_n = kn R_ij`` (Hooke), ``dF/dh = 1.5 kn sqrt(R_ij h)``
(Hertz), and the tangential ``k_t = kt sqrt(R_ij h)``, with ``kn``, ``kt`` of the contact's two
materials (:mod:`granular.model.materials`; docs/physics.md, "Contact law"). Every kind of
contact a scene has (particle-particle, and particle-wall for each wall) is checked, so a
stiffer wall, a rigid one above all, may set the step.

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

import math
from dataclasses import dataclass
from functools import lru_cache
from math import comb, pi, sqrt

import numpy as np

from .materials import describe_wall, pair_coefficients, wall_coefficients

GEAR5_CORRECTOR = (3.0 / 16.0, 251.0 / 360.0, 1.0, 11.0 / 18.0, 1.0 / 6.0, 1.0 / 60.0)
"""Gear's corrector for a 2nd-order equation with velocity-dependent forces (Allen & Tildesley,
App. E)."""


COORDINATION = 6
"""Contacts per particle of the packing bound: the isostatic coordination of frictionless
spheres. With 6 the bound sits just above 0.04 of the contact period for the paper's damping.
What the settled packings and the paper's compaction measured: benchmarks/README.md, "Time
step"."""

DEFAULT_DT_FRACTION = {"gear5": 0.04, "verlet": 0.01}
"""``integrator.dt_fraction`` when the scene leaves it out (null): the study's recommendation
(``results/studies/error_vs_runtime.md``): the largest tested fraction of the contact period
that keeps the Hooke restitution, the contact time and the compaction's sigma_33 within 0.5 %
of the closed form or the converged run, for each scheme. The orders measured:
benchmarks/README.md, "Time step"."""


def default_dt_fraction(scheme):
    """:data:`DEFAULT_DT_FRACTION` of ``scheme`` ('gear5' or 'verlet')."""
    try:
        return DEFAULT_DT_FRACTION[scheme]
    except KeyError:
        raise ValueError(f"unknown integrator scheme {scheme!r}; expected one of "
                         f"{', '.join(DEFAULT_DT_FRACTION)}") from None


class TimeStepError(ValueError):
    """An explicit time step above the stability bound."""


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
    stiffest: str = "particle-particle"   # the contact that sets the packing bound, or
    #                                       the contact period where that is shorter
    particle_dt: float = 0.0   # what dt: auto would be with the particles' contacts alone (s)

    @property
    def wall_limited(self):
        """True when a wall's contacts, not the particles' own, set the time step."""
        return self.stiffest != "particle-particle"

    def limited_by(self):
        """A clause for messages: which contact sets the step, and by how much a wall's
        shortens it."""
        if not self.wall_limited:
            return "set by the particle-particle contacts"
        return (f"set by the contacts with {self.stiffest}, which is stiffer than the "
                f"particles' own contacts (they alone would allow {self.particle_dt:.3g} s)")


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
    """Contact period, frequencies and the stability bound of a scene's particles: the
    stiffest of their contacts with each other and with each wall the scene may have (a wall
    of its own material has its own stiffness and damping, :mod:`granular.model.materials`)."""
    hertz = scene.contact.alpha == 1.5
    v_imp = impact_velocity(scene, position, velocity, radius)
    # m_ij/R_ij of any pair is a weighted mean of the partners' m/R, so the particle with the
    # smallest m/R sets the stiffest contact: against a wall (m_ij = m, R_ij = R) or against
    # its twin (m/2, R/2). Both are equal for Hooke at equal kn; for Hertz the twin is the
    # faster one.
    i = int(np.argmin(mass / radius))
    m0, r0 = float(mass[i]), float(radius[i])
    h_ref = scene.guard.max_overlap_fraction * r0    # the largest overlap a run may reach
    # (name, m_ij, R_ij, coefficients, 1/m_eff of the tangential mode times m0): the twin
    # pair, each sphere free to roll, 2 (1/m + R^2/I) = 7/m; a sphere rolling on a wall 3.5/m
    contacts = [("particle-particle", 0.5 * m0, 0.5 * r0, pair_coefficients(scene), 7.0)]
    contacts += [(f"wall {lb} ({describe_wall(scene, lb)})", m0, r0, wall_coefficients(scene, lb),
                  3.5) for lb in scene.wall_labels]
    scheme = scene.integrator.scheme
    frictional = scene.frictional
    rows = []
    for name, m, r, c, rolling in contacts:
        if hertz:
            estar = 0.75 * c.kn
            t_c = 2.87 * (m * m / (r * estar * estar * v_imp)) ** 0.2
            h_imp = (5.0 * m * v_imp ** 2 / (4.0 * c.kn * sqrt(r))) ** 0.4
            w_n = sqrt(1.5 * c.kn * sqrt(r * max(h_ref, h_imp)) / m)
        else:
            w_n = sqrt(c.kn * r / m)
            damp = 0.5 * c.gamma_n
            t_c = pi / sqrt(max(w_n * w_n - damp * damp, 1e-300))
        # the tangential spring at the largest overlap
        w_t = sqrt(rolling * c.kt * sqrt(r * h_ref) / m0) if frictional else 0.0
        rows.append((name, t_c, w_n, w_t, _bound(scheme, w_n, c.gamma_n, w_t, c.gamma_t, 1),
                     _bound(scheme, w_n, c.gamma_n, w_t, c.gamma_t, COORDINATION)))
    t_c = min(r[1] for r in rows)
    fraction = scene.integrator.auto_fraction
    # the contact whose auto step is the shortest; ties go to the particles' own
    dts = [min(fraction * r[1], r[5]) for r in rows]
    k = int(np.argmin(dts))
    return TimeScales(t_c, max(r[2] for r in rows), max(r[3] for r in rows),
                      min(r[4] for r in rows), v_imp, min(r[5] for r in rows), rows[k][0],
                      dts[0])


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


def align_dt(dt, interval):
    """The largest step (s) not above ``dt`` that makes ``interval`` (s) a whole number of
    steps, so that samples, snapshots and the end of a stage fall on their nominal times."""
    return interval / math.ceil(interval / dt * (1.0 - 1e-12))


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
            f"{auto_dt(scene, ts):.3g} s (what dt: auto gives, {ts.limited_by()})")
    return float(dt), ts
