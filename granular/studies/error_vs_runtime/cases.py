"""The analytic cases of the study: two-sphere impacts (damped Hooke, undamped Hertz) and a
sphere sliding to rolling on a floor, each with its closed form, run at many time steps.

Units: SI (s, m, kg, m/s); ``dt_fraction`` is the time step over the case's contact period.
A contact that starts part way through a step makes an impact's error depend on where: each
impact is run with the contact starting at PHASES of a step and the largest error is kept.
Sampling does not change a trajectory (samples fall on whole steps), so the run time is
measured on an unsampled run of the same steps: the best wall time of repeated runs, numba
compilation excluded.
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ...model import generate
from ...model.scene import Scene
from ...model.timestep import time_scales
from ..scenes import explicit_scene
from .closed_forms import hertz_theory, hooke_theory, kn_coef, rolling_theory, sphere_mass
from .measure import free_flight_zero, hermite_peak

SCHEMES = ("gear5", "verlet")
FRACTIONS = tuple(0.0025 * 2.0 ** k for k in range(9))   # dt / contact period: 0.0025 ... 0.64
"""Time steps of the analytic cases, as fractions of the contact period, up to the limit."""
LIMIT_FRACTION = 0.95
"""The largest step of a case: this fraction of the scheme's stability bound."""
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


@dataclass
class Case:
    """One analytic case: its scene (integrator scheme set), the closed-form values of its
    quantities, its contact period (s: dt = fraction * period), the duration of its runs (s)
    and ``measure(engine) -> {quantity: value}`` that runs an engine to the end."""
    name: str
    scene: object    # granular.model.scene.Scene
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
        from ...engine.engine import Engine  # numba for the jobs that run a case only
        return Engine(self.scene, self.particles(), dt=dt, max_energy_jump=math.inf)


def _pair(scheme, contact, gap=GAP):
    x0 = np.array([0.1, 0.2, 0.3])
    return explicit_scene([x0, x0 + (2 * R + gap) * AXIS], R,
                          [0.5 * SPEED * AXIS, -0.5 * SPEED * AXIS], contact=contact,
                          integrator={"scheme": scheme})


def onset_gap(dt, phase):
    """Initial gap (m) of an impact at approach speed SPEED that makes the contact start
    ``phase`` (0-1) of the way through a step of ``dt``, near GAP."""
    return (math.floor(GAP / (SPEED * dt)) + phase) * SPEED * dt


def _pair_gap(e):
    """(overlap h, its rate dh/dt) of the pair."""
    pos, vel = e.particles.pos, e.particles.vel
    d = pos[0] - pos[1]
    dist = np.linalg.norm(d)
    return 2 * R - dist, -float((vel[0] - vel[1]) @ d / dist)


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
    sc = explicit_scene([[0.1, 0.3, lever]], R, [[v0, 0.0, 0.0]], material=material,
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
            p = e.particles
            rows.append((e.time, p.vel[0, 0] - p.omega[0, 1] * p.pos[0, 2]))
            return rows[-1][1] <= 0.0

        eng.run(max(0.8 * t_star - 2.0 * eng.dt, 0.0), 1.0)
        probe(eng)
        eng.run(duration - eng.time, eng.dt, probe)           # per step up to the crossing
        (t0, s0), (t1, s1) = rows[-3], rows[-2]               # the last two sliding samples
        crossing = t1 + s1 * (t1 - t0) / (s0 - s1)
        eng.run(duration - eng.time, 1.0)
        return {"transition_time": crossing, "final_speed": float(eng.particles.vel[0, 0])}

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
