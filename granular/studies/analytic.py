"""Error against run time of the two integrators, Gear-5 and velocity Verlet (issue 5, item 1).

Units: SI (s, m, kg, m/s); errors are relative (dimensionless); run times are wall-clock
seconds of :func:`time.perf_counter` around :meth:`granular.simulate.Engine.run` (or
:func:`granular.simulate.compact`), taken after a warm-up run so that numba compilation
and cache loading are excluded, the best of ``repeat`` runs.

Cases and their closed forms (REFERENCE.md, "Analytic impacts"; the law of DESIGN.md):

``hooke``
    Two equal spheres (R = 0.03 m, the paper's material) meet head-on at 1 m/s along an
    oblique line, linear spring-dashpot (alpha = 1, gamma_n = 60 1/s), no gravity, no
    friction: contact duration ``t_c = pi/w_d``, ``w_d^2 = k/m_ij - gamma_n^2/4`` and
    restitution ``e = exp(-gamma_n t_c/2)`` (the contact ends when h returns to 0).
``hertz``
    The same pair, undamped Hertz law: contact duration
    ``t_c = 2 (h_max/v) int_0^1 dx/sqrt(1 - x^(5/2))``, peak overlap
    ``h_max = (15 m* v^2/(16 E* sqrt(R*)))^(2/5)`` and rebound speed = approach speed.
``sliding``
    A sphere (R = 0.03 m, E = 10 MPa) resting on the floor at its static overlap h_s and
    launched at v0 = 1 m/s without spin, mu = 0.3, gravity: it slides until ``t*`` and then
    rolls at ``v_f``. With the lever L = R - h_s of the wall contact (granular.contact) the
    rigid-body closed forms are ``t* = v0/(mu g (1 + m L^2/I))`` and
    ``v_f = v0/(1 + I/(m L^2))`` (2 v0/(7 mu g) and 5 v0/7 for L = R; the correction is
    1e-4 here). The tangential dashpot is raised to gamma_t = 200 1/s so that the elastic
    stick oscillation after t* (a property of the model, not of the integrator) has died
    out, to 1e-13, when v_f is read at the end of the run.

Measurement (exact for the discrete trajectory, so that what is measured is the
integrator's error and not the sampling's): the pair moves freely before and after the
contact, so the contact start and end are the zero crossings of the free-flight lines,
``t - h/h'``, before (the initial state) and after (the final state, once Gear-5's higher
derivatives have rung down after separation). The peak overlap is the maximum of the cubic
Hermite interpolant of (h, h') between the two per-step samples around h' = 0 (error
O(dt^4)). The transition time is where the slip velocity ``v - w L`` of the sliding phase
(linear in time: constant forces) reaches zero, extrapolated from the last two sliding
samples; the final speed is v at the end. A contact that starts part way through a step
makes an impact's error depend on where: each impact is run with the contact starting at
PHASES of a step and the largest error is kept. Sampling does not change a trajectory
(samples fall on whole steps), so the run time is measured on an unsampled run of the same
steps.

The paper's scene (:func:`compaction_rows`): the compaction stage of the paper from the
workflow's settled state at several time steps (``dt = interval/n``, so that every run
samples at the same instants), compared with the same scheme's run at REFERENCE_FRACTION
(self-convergence; the two schemes' references are compared too): the largest difference of
sigma_33 (Eq. 1) and of the bottom reaction over the run relative to their largest
magnitude, and the RMS difference of the final positions relative to the mean radius. The
compaction lasts ``duration`` (0.2 s by default instead of the paper's 1 s) to keep the
study affordable.

:func:`summarise` fits the observed order (the slope of log error against log dt over the
asymptotic range ``dt_fraction <= FIT_MAX_FRACTION``) and finds the largest dt_fraction that
keeps a quantity within a target accuracy; :func:`figure` and :func:`markdown` draw the
figure and the table from the summary dataset only.
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from .. import generate, simulate
from ..scene import WALL_LABELS, Scene
from ..timestep import DEFAULT_DT_FRACTION, law_coefficients, time_scales

SCHEMES = ("gear5", "verlet")
FRACTIONS = tuple(0.0025 * 2.0 ** k for k in range(9))   # dt / contact period: 0.0025 ... 0.64
"""Time steps of the analytic cases, as fractions of the contact period, up to the limit."""
LIMIT_FRACTION = 0.95
"""The largest step of a case: this fraction of the scheme's stability bound."""
FIT_MAX_FRACTION = 0.02
"""The observed order is fitted on the steps up to this fraction of the contact period."""
ROUNDOFF = 1e-11
"""Errors below this are round-off: left out of the fits, drawn at this floor."""
TARGET = 0.005
"""The accuracy the recommended time step is sized for (0.5 %)."""

R = 0.03            # m, the paper's smallest radius
SPEED = 1.0         # m/s, approach speed of the impacts
GAP = 0.0013        # m, initial surface gap of the impacts
AXIS = np.array([1.0, 2.0, 2.0]) / 3.0   # oblique line of centres

QUANTITIES = {
    "hooke": ("restitution", "contact_time"),
    "hertz": ("contact_time", "peak_overlap", "rebound_speed"),
    "sliding": ("transition_time", "final_speed"),
    "compaction": ("sigma33", "bottom_reaction", "positions"),
}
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
"""The quantities the recommended time step must keep within TARGET (issue 5)."""


# ------------------------------------------------------------------ measurement helpers


def kn_coef(material):
    """(2/3) E/(1 - nu^2) (Pa): Hooke k = kn_coef R_ij, Hertz F = kn_coef sqrt(R_ij) h^1.5."""
    return law_coefficients(material)[0]


def sphere_mass(material, radius):
    """Mass (kg) of a sphere of ``radius`` (m) of the scene's density."""
    return material.density * 4.0 / 3.0 * math.pi * radius ** 3


def free_flight_zero(t, h, dhdt):
    """Time at which a free-flight line through (t, h) of slope ``dhdt`` crosses h = 0."""
    return t - h / dhdt


def contact_times(t, h):
    """Start and end of the (single) contact of sampled overlaps ``h`` at times ``t``: zero
    crossings of h, linearly interpolated between samples (error O(dt^2) at the end, where h
    is curved; :func:`free_flight_zero` is exact where the motion outside contact is free)."""
    on = np.flatnonzero(h > 0.0)
    if not (on.size and on[0] > 0 and on[-1] < len(h) - 1):
        raise ValueError("the contact is not resolved by the samples")
    a, b = on[0], on[-1]
    t_on = t[a - 1] + (t[a] - t[a - 1]) * (-h[a - 1]) / (h[a] - h[a - 1])
    t_off = t[b] + (t[b + 1] - t[b]) * h[b] / (h[b] - h[b + 1])
    return t_on, t_off


def parabola_peak(h):
    """Largest value of a sampled smooth curve: the vertex of the parabola through the
    largest sample and its neighbours (error O(dt^3))."""
    k = int(np.argmax(h))
    y0, y1, y2 = h[k - 1], h[k], h[k + 1]
    return y1 + (y2 - y0) ** 2 / (8.0 * (2.0 * y1 - y0 - y2))


def hermite_peak(t, h, dhdt):
    """Largest value of a curve sampled with its derivative: the maximum of the cubic
    Hermite interpolant between the two samples where ``dhdt`` turns from positive to
    non-positive (error O(dt^4)). Returns ``(t_peak, h_peak)``."""
    t, h, d = map(np.asarray, (t, h, dhdt))
    k = np.flatnonzero((d[:-1] > 0.0) & (d[1:] <= 0.0))
    if not k.size:
        raise ValueError("no maximum between the samples")
    k = int(k[0])
    dt = t[k + 1] - t[k]
    y0, y1, m0, m1 = h[k], h[k + 1], d[k] * dt, d[k + 1] * dt
    # p(s) = a s^3 + b s^2 + m0 s + y0 on s in [0, 1]
    a = 2.0 * y0 + m0 - 2.0 * y1 + m1
    b = -3.0 * y0 - 2.0 * m0 + 3.0 * y1 - m1
    roots = np.roots([3.0 * a, 2.0 * b, m0])
    s = [r.real for r in roots if abs(r.imag) < 1e-12 and -1e-9 <= r.real <= 1.0 + 1e-9]
    s = min(s, key=lambda x: abs(x - 0.5)) if s else (0.0 if y0 > y1 else 1.0)
    return t[k] + s * dt, ((a * s + b) * s + m0) * s + y0


# ------------------------------------------------------------------------ closed forms


def hooke_theory(material, m_ij, r_ij, gamma_n):
    """``(t_c, e)`` of a linear spring-dashpot impact (contact ends at h = 0)."""
    omega_d = math.sqrt(kn_coef(material) * r_ij / m_ij - gamma_n ** 2 / 4.0)
    t_c = math.pi / omega_d
    return t_c, math.exp(-gamma_n * t_c / 2.0)


def hertz_theory(material, m_ij, r_ij, v):
    """``(h_max, t_c exact, t_c of REFERENCE.md's 2.87 formula)`` of an undamped Hertz impact."""
    from scipy.integrate import quad
    e_star = material.youngs_modulus / (2.0 * (1.0 - material.poisson_ratio ** 2))
    h_max = (15.0 * m_ij * v ** 2 / (16.0 * e_star * math.sqrt(r_ij))) ** 0.4
    # energy: m/2 h'^2 + (2/5)(4/3) E* sqrt(R) h^(5/2) = m v^2/2
    integral = quad(lambda x: 1.0 / math.sqrt(1.0 - x ** 2.5), 0.0, 1.0)[0]
    t_c = 2.0 * integral * h_max / v
    t_c_287 = 2.87 * (m_ij ** 2 / (r_ij * e_star ** 2 * v)) ** 0.2
    return h_max, t_c, t_c_287


def rolling_theory(mu, g, v0, radius, lever):
    """``(t*, v_f)`` of a solid sphere launched sliding at ``v0`` without spin on a floor of
    friction ``mu``, with the contact force acting at ``lever`` below the centre."""
    ratio = 2.5 * lever ** 2 / radius ** 2          # m L^2 / I, I = 2/5 m R^2
    return v0 / (mu * g * (1.0 + ratio)), v0 / (1.0 + 1.0 / ratio)


# ------------------------------------------------------------------------------ cases


@dataclass
class Case:
    """One analytic case: its scene (integrator scheme set), the closed-form values of its
    quantities, its contact period (s: dt = fraction * period), the duration of its runs (s)
    and ``measure(engine) -> {quantity: value}`` that runs an engine to the end."""
    name: str
    scene: Scene
    exact: dict
    period: float
    duration: float
    measure: callable
    bound: float = field(default=None)

    def particles(self):
        return generate.particles(self.scene)

    def engine(self, dt):
        """An engine at ``dt`` (forced past the scene's check), the energy guard off: near
        the stability limit an impact resolved in a few steps may gain energy, which is
        the integrator's error this study measures."""
        return simulate.Engine(self.scene, self.particles(), dt=dt, max_energy_jump=math.inf)


def _explicit(position, radius, velocity, **sections):
    mapping = {"box": {"walls": []}, "gravity": [0.0, 0.0, 0.0], "checkpoint": {"interval": None}}
    mapping.update(sections)
    mapping["particles"] = {"explicit": {"position": np.asarray(position, float).tolist(),
                                         "velocity": np.asarray(velocity, float).tolist(),
                                         "radius": radius, "overlap_tolerance": 1e-3}}
    return Scene.from_mapping(mapping)


def _pair(scheme, contact, gap=GAP):
    x0 = np.array([0.1, 0.2, 0.3])
    return _explicit([x0, x0 + (2 * R + gap) * AXIS], R,
                     [0.5 * SPEED * AXIS, -0.5 * SPEED * AXIS], contact=contact,
                     integrator={"scheme": scheme})


def onset_gap(dt, phase):
    """Initial gap (m) of an impact at approach speed SPEED that makes the contact start
    ``phase`` (0-1) of the way through a step of ``dt``, near GAP."""
    return (math.floor(GAP / (SPEED * dt)) + phase) * SPEED * dt


def _pair_gap(e):
    """(overlap h, its rate dh/dt) of the pair."""
    d = e.pos[0] - e.pos[1]
    dist = np.linalg.norm(d)
    return 2 * R - dist, -float((e.vel[0] - e.vel[1]) @ d / dist)


def hooke_case(scheme, gap=GAP):
    sc = _pair(scheme, {"alpha": 1, "friction": 0.0, "damping_normal": 60.0}, gap)
    m = sphere_mass(sc.material, R)
    t_c, e = hooke_theory(sc.material, 0.5 * m, 0.5 * R, sc.contact.damping_normal)
    t_on = gap / SPEED

    def measure(eng):
        eng.run(2.5 * t_c + t_on - eng.time, 1.0)
        h, dh = _pair_gap(eng)
        return {"restitution": -dh / SPEED,
                "contact_time": free_flight_zero(eng.time, h, dh) - t_on}

    return Case("hooke", sc, {"restitution": e, "contact_time": t_c}, t_c, 2.5 * t_c + t_on,
                measure)


def hertz_case(scheme, gap=GAP):
    sc = _pair(scheme, {"alpha": 1.5, "friction": 0.0, "damping_normal": 0.0}, gap)
    m = sphere_mass(sc.material, R)
    h_max, t_c, _ = hertz_theory(sc.material, 0.5 * m, 0.5 * R, SPEED)
    t_on = gap / SPEED
    duration = 2.5 * t_c + t_on

    def measure(eng):
        rows = []

        def probe(e):
            h, dh = _pair_gap(e)
            rows.append((e.time, h, dh))
            return len(rows) > 2 and rows[-1][2] <= 0.0 < rows[-2][2]

        eng.run(max(t_on + 0.3 * t_c - 2.0 * eng.dt, 0.0), 1.0)
        probe(eng)
        eng.run(duration - eng.time, eng.dt, probe)          # per step up to the peak
        t, h, dh = map(np.array, zip(*rows))
        _, peak = hermite_peak(t, h, dh)
        eng.run(duration - eng.time, 1.0)
        h, dh = _pair_gap(eng)
        return {"contact_time": free_flight_zero(eng.time, h, dh) - t_on,
                "peak_overlap": peak, "rebound_speed": -dh}

    return Case("hertz", sc, {"contact_time": t_c, "peak_overlap": h_max,
                              "rebound_speed": SPEED}, t_c, duration, measure)


def sliding_case(scheme, gap=None, mu=0.3, g=9.81, v0=1.0, young=1.0e7, gamma_t=200.0):
    material = {"youngs_modulus": young, "poisson_ratio": 0.3, "shear_modulus": young / 2.6}
    base = Scene.from_mapping({"material": material})
    m = sphere_mass(base.material, R)
    h_s = m * g / (kn_coef(base.material) * R)
    lever = R - h_s
    sc = _explicit([[0.1, 0.3, lever]], R, [[v0, 0.0, 0.0]], material=material,
                   box={"walls": ["z_min"]}, gravity=[0.0, 0.0, -g],
                   contact={"alpha": 1, "friction": mu, "damping_tangential": gamma_t},
                   integrator={"scheme": scheme})
    t_star, v_f = rolling_theory(mu, g, v0, R, lever)
    duration = 3.5 * t_star
    period = time_scales(sc, *(generate.particles(sc)[k] for k in
                               ("position", "velocity", "radius", "mass"))).contact_period

    def measure(eng):
        rows = []

        def probe(e):
            rows.append((e.time, e.vel[0, 0] - e.omega[0, 1] * e.pos[0, 2]))
            return rows[-1][1] <= 0.0

        eng.run(max(0.8 * t_star - 2.0 * eng.dt, 0.0), 1.0)
        probe(eng)
        eng.run(duration - eng.time, eng.dt, probe)           # per step up to the crossing
        (t0, s0), (t1, s1) = rows[-3], rows[-2]               # the last two sliding samples
        crossing = t1 + s1 * (t1 - t0) / (s0 - s1)
        eng.run(duration - eng.time, 1.0)
        return {"transition_time": crossing, "final_speed": float(eng.vel[0, 0])}

    return Case("sliding", sc, {"transition_time": t_star, "final_speed": v_f}, period,
                duration, measure)


CASES = {"hooke": hooke_case, "hertz": hertz_case, "sliding": sliding_case}
PHASES = {"hooke": (0.125, 0.375, 0.625, 0.875), "hertz": (0.125, 0.375, 0.625, 0.875),
          "sliding": (None,)}
"""Where within a step each impact starts (fractions of a step): the error of a case is the
largest over these, since a contact that starts mid-step makes it depend on the phase."""


def case(name, scheme, dt=None, phase=None):
    """The analytic case ``name`` (hooke, hertz, sliding) integrated by ``scheme``, with the
    engine's stability bound of its scene filled in; for an impact with ``dt`` and
    ``phase``, its gap is set so that the contact starts that far through a step."""
    c = CASES[name](scheme, GAP if dt is None or phase is None else onset_gap(dt, phase))
    p = c.particles()
    c.bound = time_scales(c.scene, p["position"], p["velocity"], p["radius"], p["mass"]).bound
    return c


def fractions_for(c, fractions=FRACTIONS):
    """The dt fractions of a case: those below the scheme's bound, and the bound's
    LIMIT_FRACTION as the last."""
    top = LIMIT_FRACTION * c.bound / c.period
    return sorted([f for f in fractions if f < 0.9 * top] + [top])


def run_time(c, dt, repeat=3, min_total=0.02):
    """Best wall time (s) of at least ``repeat`` unsampled runs of the case at ``dt`` (engine
    set-up excluded), repeated up to 50 times while they add up to less than ``min_total``;
    and the best CPU time (s, :func:`time.process_time`) of the same runs."""
    best, best_cpu, total, count = math.inf, math.inf, 0.0, 0
    while count < repeat or (total < min_total and count < 50):
        eng = c.engine(dt)
        t0, c0 = time.perf_counter(), time.process_time()
        eng.run(c.duration, c.duration)
        seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
        best, best_cpu = min(best, seconds), min(best_cpu, cpu)
        total, count = total + seconds, count + 1
    return best, best_cpu


def analytic_rows(names=tuple(CASES), schemes=SCHEMES, fractions=FRACTIONS, repeat=3):
    """Measure every case, scheme and dt fraction: a list of row dicts (case, quantity,
    scheme, dt_fraction, dt, value, exact, error, run_time, bound_fraction)."""
    rows = []
    for name in names:
        for scheme in schemes:
            c = case(name, scheme)
            warm = c.engine(c.period * fractions[0])
            warm.run(c.duration, c.duration)                  # compile / load numba caches
            for f in fractions_for(c, fractions):
                dt = f * c.period
                runs = [case(name, scheme, dt, ph) for ph in PHASES[name]]
                measured = [r.measure(r.engine(dt)) for r in runs]
                seconds, cpu = run_time(runs[0], dt, repeat)
                for q in QUANTITIES[name]:
                    errors = [abs(m[q] / c.exact[q] - 1.0) for m in measured]
                    worst = int(np.argmax(errors))
                    rows.append(dict(case=name, quantity=q, scheme=scheme, dt_fraction=f,
                                     dt=dt, value=measured[worst][q], exact=c.exact[q],
                                     error=errors[worst], run_time=seconds, cpu_time=cpu,
                                     bound_fraction=c.bound / c.period, stable=1))
    return rows


# ---------------------------------------------------------------- the paper's compaction


COMPACTION_FRACTIONS = (0.0025, 0.005, 0.01, 0.02, 0.04, 0.08, 0.16)
"""dt fractions (of the scene's contact period) of the compaction study, below the bound."""
REFERENCE_FRACTION = 0.00125
"""dt fraction of each scheme's reference compaction run (half the finest compared)."""


def compaction_dt(scene, state, fraction):
    """A time step near ``fraction`` of the scene's contact period that divides the
    compaction sample interval (so every run samples at the same instants): ``(dt, the
    fraction it is, the scheme's bound in s)``."""
    ts = time_scales(scene, state["position"], state["velocity"], state["radius"],
                     state["mass"])
    interval = scene.compact.sample_interval
    n = max(1, round(interval / (fraction * ts.contact_period)))
    dt = interval / n
    return dt, dt / ts.contact_period, ts.bound


def _compaction_series(result):
    bottom = -result.wall_force[:, WALL_LABELS.index("z_min"), 2]
    return {"time": result.time, "sigma33": result.stress_eq1[:, 2, 2], "bottom": bottom,
            "position": result.state["position"], "radius": result.state["radius"]}


def compaction_errors(s, ref):
    """Errors of a compaction run's series ``s`` against the reference ``ref``: the largest
    difference of sigma_33 and of the bottom reaction over the run, relative to the largest
    magnitude of the reference's, and the RMS difference of the final positions relative to
    the mean radius."""
    return {
        "sigma33": float(np.abs(s["sigma33"] - ref["sigma33"]).max()
                         / np.abs(ref["sigma33"]).max()),
        "bottom_reaction": float(np.abs(s["bottom"] - ref["bottom"]).max()
                                 / np.abs(ref["bottom"]).max()),
        "positions": float(np.sqrt(((s["position"] - ref["position"]) ** 2).sum(axis=1).mean())
                           / ref["radius"].mean()),
    }


def compaction_rows(scene, state, case_name, schemes=SCHEMES, fractions=COMPACTION_FRACTIONS,
                    duration=0.2, reference_fraction=REFERENCE_FRACTION):
    """The compaction stage of ``scene`` from the settled ``state`` (a state dict), lasting
    ``duration`` (s) instead of ``compact.duration``, at each scheme and dt fraction below
    LIMIT_FRACTION of the scheme's single-contact stability bound. The errors are against
    the same scheme's run at ``reference_fraction`` (self-convergence); a run the guard
    stops (a dense packing is less stable than one contact) is kept with ``stable = 0`` and
    no errors. Returns ``(rows, reference)``: row dicts as :func:`analytic_rows`, and the
    difference of the two schemes' reference runs (by :func:`compaction_errors`)."""
    rows, refs = [], {}
    for scheme in schemes:
        base = scene.updated({"integrator": {"scheme": scheme}, "compact": {"duration": duration},
                              "checkpoint": {"interval": None}})
        dt, _, bound = compaction_dt(base, state, fractions[0])
        warm = base.updated({"integrator": {"dt": dt},
                             "compact": {"duration": 2 * base.compact.sample_interval}})
        simulate.compact(warm, state, progress_every=1e9)     # compile / load numba caches
        runs = {}
        for f in (reference_fraction,) + tuple(fractions):
            dt, actual, bound = compaction_dt(base, state, f)
            if dt >= LIMIT_FRACTION * bound:
                continue
            sc = base.updated({"integrator": {"dt": dt}})
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                result = _compaction_series(simulate.compact(sc, state, progress_every=1e9))
            except simulate.InstabilityError:
                result = None
            runs[f] = (dt, actual, (time.perf_counter() - t0, time.process_time() - c0),
                       bound, result)
        ref = refs[scheme] = runs.pop(reference_fraction)[4]
        for f, (dt, actual, (seconds, cpu), bound, s) in runs.items():
            errors = compaction_errors(s, ref) if s is not None else {}
            for q in QUANTITIES["compaction"]:
                rows.append(dict(case=case_name, quantity=q, scheme=scheme, dt_fraction=actual,
                                 dt=dt, value=np.nan, exact=np.nan,
                                 error=errors.get(q, np.nan), run_time=seconds, cpu_time=cpu,
                                 bound_fraction=bound * actual / dt, stable=int(s is not None)))
                if s is not None:
                    last = {"sigma33": s["sigma33"][-1], "bottom_reaction": s["bottom"][-1],
                            "positions": float(np.abs(s["position"] - ref["position"]).max())}
                    first = {"sigma33": ref["sigma33"][-1], "bottom_reaction": ref["bottom"][-1],
                             "positions": 0.0}
                    rows[-1].update(value=float(last[q]), exact=float(first[q]))
    between = (compaction_errors(refs["gear5"], refs["verlet"])
               if {"gear5", "verlet"} <= set(refs) else {})
    return rows, between


# ---------------------------------------------------------------- datasets and summary

_ROW_VARS = {
    "case": ("", "case of the study"),
    "quantity": ("", "measured quantity"),
    "scheme": ("", "integration scheme"),
    "dt_fraction": ("1", "time step over the case's contact period (integrator.dt_fraction)"),
    "dt": ("s", "time step"),
    "value": ("1", "measured value (SI units of the quantity)"),
    "exact": ("1", "closed-form value, or the reference run's (SI units of the quantity)"),
    "error": ("1", "relative error against the closed form or the reference run"),
    "run_time": ("s", "wall-clock run time, best of the repeats, compilation excluded"),
    "cpu_time": ("s", "CPU time of the process over the same runs (best of the repeats)"),
    "bound_fraction": ("1", "the scheme's single-contact stability bound over the contact period"),
    "stable": ("1", "1 when the run finished, 0 when the guard stopped it"),
}


def rows_dataset(rows):
    """An ``xarray.Dataset`` over the dimension ``run`` of the study's row dicts."""
    data = {}
    for k, (units, long_name) in _ROW_VARS.items():
        values = [r.get(k, np.nan) for r in rows]
        arr = np.array(values, dtype=object if isinstance(values[0], str) else
                       (np.int8 if k == "stable" else float))
        data[k] = xr.Variable(("run",), arr, {"units": units, "long_name": long_name}
                              if units else {"long_name": long_name})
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
    :data:`granular.timestep.DEFAULT_DT_FRACTION`) and largest fraction within ``target``;
    and ``recommended_dt_fraction(scheme)``: the smallest such fraction over the CRITICAL
    quantities, with the quantity that sets it."""
    defaults = dict(DEFAULT_DT_FRACTION if defaults is None else defaults)
    rows = xr.concat([d[list(_ROW_VARS)] for d in datasets_in], dim="run")
    for v in rows.variables.values():
        v.encoding = {}            # a string width read from one input must not truncate others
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
                         order_points=n, error_at_default=_loglog_at(f[st], e[st], defaults[key[2]]),
                         fraction_within_target=within, fraction_from_fit=fit_f,
                         largest_stable_fraction=float(f[st].max()) if st.any() else np.nan,
                         exact_to_roundoff=int(bool(st.any()) and bool(np.all(e[st] <= ROUNDOFF)))))
    meta = {
        "fit_case": ("", "case"), "fit_quantity": ("", "quantity"), "fit_scheme": ("", "scheme"),
        "order": ("1", f"observed order: slope of log error vs log dt for dt_fraction <= {FIT_MAX_FRACTION:g}"),
        "order_points": ("1", "number of time steps in the fit"),
        "error_at_default": ("1", "relative error at the scheme's default dt_fraction (log-log interpolated)"),
        "fraction_within_target": ("1", f"largest tested dt_fraction with error <= {target:g} there and below"),
        "fraction_from_fit": ("1", f"dt_fraction where the fitted power law reaches {target:g}"),
        "largest_stable_fraction": ("1", "largest dt_fraction that ran stably"),
        "exact_to_roundoff": ("1", f"1 when every error is below {ROUNDOFF:g} (round-off)"),
    }
    out = rows.copy()
    for k, (units, long_name) in meta.items():
        values = [r[k] for r in fits]
        arr = np.array(values, dtype=object if isinstance(values[0], str) else float)
        attrs = {"long_name": long_name} | ({"units": units} if units else {})
        out[k] = xr.Variable(("fit",), arr, attrs)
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
    out["recommended_dt_fraction"] = xr.Variable(
        ("scheme_name",), np.array(rec, float),
        {"units": "1", "long_name": f"largest tested dt_fraction keeping {', '.join(CRITICAL)} "
                                    f"within {target:g} in every case"})
    out["recommendation_set_by"] = xr.Variable(("scheme_name",), np.array(limit, dtype=object),
                                               {"long_name": "case/quantity that sets it"})
    if refs:
        out["reference_difference"] = xr.concat(refs, dim="compaction_case")
    out["default_dt_fraction"] = xr.Variable(
        ("scheme_name",), np.array([defaults[s] for s in schemes], float),
        {"units": "1", "long_name": "dt_fraction of dt: auto when the scene gives none"})
    out.attrs["target_accuracy"] = target
    return out


def _defaults(summary):
    """scheme -> default dt_fraction of a summary dataset."""
    return dict(zip(summary["scheme_name"].values.astype(str),
                    summary["default_dt_fraction"].values.astype(float)))


# ------------------------------------------------------------------------ figure, table

CASE_TITLES = {"hooke": "damped Hooke impact", "hertz": "undamped Hertz impact",
               "sliding": "sliding to rolling"}
SCHEME_LABELS = {"gear5": "Gear-5", "verlet": "Verlet"}
FIGSIZE = (7.0, 4.6)
"""Size (in) of the error-against-run-time figure: two journal columns, 2 x 3 panels."""


def _case_title(name):
    if name.startswith("compaction_mu"):
        return f"paper compaction, $\\mu$ = {name[len('compaction_mu'):]}"
    return CASE_TITLES.get(name, name)


def _fits(summary):
    keys = [summary[k].values.astype(str) for k in ("fit_case", "fit_quantity", "fit_scheme")]
    return {(c, q, s): k for k, (c, q, s) in enumerate(zip(*keys))}


def _order_text(summary, k):
    if int(summary["exact_to_roundoff"].values[k]):
        return "exact"
    p = summary["order"].values[k]
    return f"p = {p:.1f}" if np.isfinite(p) else "p = n/a"


def figure(summary, out):
    """Error against run time, one log-log panel per case, both integrators (Gear-5 solid
    line and filled circles, Verlet dashed line and open squares), one colour per quantity;
    the fitted order in the legend; the target accuracy dotted; the runs at the default
    dt_fraction ringed; the last panel explains. Drawn from the summary dataset of
    :func:`summarise` only. Writes the PNG ``out``."""
    from matplotlib import ticker
    from matplotlib.lines import Line2D

    from .. import figures as F
    plt = F.plt
    cases = list(dict.fromkeys(summary["case"].values.astype(str)))
    fits = _fits(summary)
    case, qty, sch = (summary[k].values.astype(str) for k in ("case", "quantity", "scheme"))
    frac, err, rt, stable = (summary[k].values for k in ("dt_fraction", "error", "run_time", "stable"))
    target = float(summary.attrs.get("target_accuracy", TARGET))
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
                        x, y, f = rt[sel][o], np.maximum(err[sel][o], ROUNDOFF), frac[sel][o]
                        drawn.append(y)
                        orders.append(_order_text(summary, fits[name, q, scheme]))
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
                f"contact period to {LIMIT_FRACTION:g} of each scheme's\n"
                "single-contact stability bound.\n\n"
                "solid, filled: Gear-5; dashed, open: Verlet.\n"
                "p = Gear-5 | Verlet: observed order, slope\n"
                f"of log error against log dt for dt/t_c <= {FIT_MAX_FRACTION:g};\n"
                "exact: round-off only.\n"
                "ringed: the default dt/t_c (" + ", ".join(
                    f"{SCHEME_LABELS.get(k, k)} {v:g}" for k, v in defaults.items()) + ").\n"
                f"dotted: {100 * target:g} % error.\n"
                f"errors below {ROUNDOFF:g} drawn at {ROUNDOFF:g}.\n"
                "impacts and sliding: against closed forms;\n"
                "compaction: against the same scheme\n"
                "at half the finest dt.",
                transform=axes[len(cases)].transAxes, va="top", fontsize=6.5, linespacing=1.3)
            F._save(fig, out, F._sources(summary))
        finally:
            plt.close(fig)


def _g(x, fmt=".3g"):
    return "-" if x is None or not np.isfinite(x) else format(x, fmt)


def markdown(summary):
    """The study's table (Markdown) from the summary dataset: per case, quantity and scheme
    the observed order, the error and run time at the default dt_fraction, the largest
    fraction within the target accuracy (tested, and from the fitted power law), the
    largest stable fraction; then the recommendation."""
    target = float(summary.attrs.get("target_accuracy", TARGET))
    defaults = _defaults(summary)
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
        f"| case | quantity | scheme | order p | error at the default | run time at the default (s) "
        f"| CPU time (s) | largest dt_fraction within {100 * target:g} % (tested) "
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
        lines += [f"- {c}, {SCHEME_LABELS.get(s, s)}, dt_fraction = {f:.4g}" for c, s, f in unstable]
    if "reference_difference" in summary:
        lines += ["", "Difference of the two schemes' reference compaction runs (bounds the "
                      "accuracy of the self-convergence errors):"]
        d = summary["reference_difference"]
        for c in d["compaction_case"].values.astype(str):
            vals = ", ".join(f"{q} {float(d.sel(compaction_case=c, compaction_quantity=q)):.2e}"
                             for q in d["compaction_quantity"].values.astype(str))
            lines.append(f"- {c}: {vals}")
    return "\n".join(lines) + "\n"


def compaction_dataset(rows, between):
    """Row dataset of the compaction study with ``reference_difference(compaction_case,
    compaction_quantity)``: ``between`` maps a case to the difference of its two schemes'
    reference runs (:func:`compaction_errors`)."""
    ds = rows_dataset(rows)
    cases = list(between)
    qs = list(QUANTITIES["compaction"])
    ds["reference_difference"] = xr.Variable(
        ("compaction_case", "compaction_quantity"),
        np.array([[between[c].get(q, np.nan) for q in qs] for c in cases], float),
        {"units": "1", "long_name": "difference of the Gear-5 and Verlet reference runs"})
    return ds.assign_coords(compaction_case=np.array(cases, dtype=object),
                            compaction_quantity=np.array(qs, dtype=object))


# ------------------------------------------------------------- stages of the workflow


def run_analytic(out, repeat=3, fractions=FRACTIONS):
    """Write the analytic cases' rows (``analytic.nc``)."""
    from .. import datasets
    rows = analytic_rows(fractions=fractions, repeat=repeat)
    return datasets.write(rows_dataset(rows), out, "study-analytic",
                          {"cases": list(CASES), "schemes": list(SCHEMES),
                           "fractions": list(fractions), "phases": PHASES, "repeat": repeat},
                          title="error against run time: analytic cases")


def run_compaction(scenes, out, duration=0.2, fractions=COMPACTION_FRACTIONS,
                   reference_fraction=REFERENCE_FRACTION):
    """Write the compaction study's rows (``compaction_dt.nc``); ``scenes`` maps a case name
    (e.g. ``compaction_mu0``) to ``(scene, settled state file)``."""
    from .. import datasets
    from ..stages import parameters
    rows, between, parents, params = [], {}, [], {}
    for name, (scene, settled) in scenes.items():
        ds = datasets.open_dataset(settled, "settle")
        parents.append(ds.attrs["dataset_id"])
        r, b = compaction_rows(scene, datasets.state_from_dataset(ds), name,
                               fractions=fractions, duration=duration,
                               reference_fraction=reference_fraction)
        rows += r
        between[name] = b
        params[name] = parameters(scene, "compact")
    return datasets.write(compaction_dataset(rows, between), out, "study-compaction",
                          {"scenes": params, "duration": duration, "fractions": list(fractions),
                           "reference_fraction": reference_fraction}, parents,
                          title="error against run time: the paper's compaction stage")


def run_summary(inputs, out_nc, out_png, out_md, target=TARGET):
    """Write ``error_vs_runtime.nc`` (rows, fits, recommendation) from the row datasets
    ``inputs``, then its figure and table, drawn from the written file."""
    from .. import datasets
    loaded = [datasets.open_dataset(f, ("study-analytic", "study-compaction")) for f in inputs]
    summary = summarise(loaded, target)
    datasets.write(summary, out_nc, "study-error-vs-runtime", {"target": target},
                   [d.attrs["dataset_id"] for d in loaded], title="error against run time")
    written = datasets.open_dataset(out_nc, "study-error-vs-runtime")
    figure(written, out_png)
    with datasets.atomic_path(out_md) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(markdown(written))
    return written
