"""Time step: the stability bounds of Gear-5 and Verlet (docs/formulas.md, "Critical time step"
and "5th-order Gear predictor-corrector"), checked against the quoted values, a closed form,
and real Engine runs on either side of the bound; the refusal of a too large explicit dt; and
the ``auto`` step of the paper's scene, computed here from the contact law."""

import math
import re

import numpy as np
import pytest
from scipy.integrate import quad

from granular.engine.engine import Engine
from granular.engine.status import InstabilityError
from granular.model import generate
from granular.model.scene import Scene
from granular.model.timestep import (
    COORDINATION,
    TimeStepError,
    auto_dt,
    stability_limit,
    time_scales,
)

SCHEMES = ["gear5", "verlet"]


def kn_coef(material):
    """(2/3) E/(1 - nu^2) (Pa): Hooke k = kn_coef R_ij."""
    return 2.0 / 3.0 * material.youngs_modulus / (1.0 - material.poisson_ratio ** 2)


# ---------------------------------------------------------------- the bounds themselves


@pytest.mark.parametrize("zeta, expected, tol", [(0.0, 0.31, 0.01), (0.1, 0.5, 0.02),
                                                 (0.5, 0.16, 0.01)])
def test_gear5_stability_limit_matches_reference(zeta, expected, tol):
    """Gear-5 on x'' = -w^2 x - 2 zeta w x' is stable to w dt ~ 0.31 (zeta 0), 0.5 (0.1),
    0.16 (0.5)."""
    assert stability_limit("gear5", zeta) == pytest.approx(expected, abs=tol)


@pytest.mark.parametrize("zeta", [0.0, 0.1, 0.5, 5.0, 20.0, 300.0])
def test_verlet_stability_limit_closed_form(zeta):
    """Central difference with lagged damping velocity: stable for
    w dt < 2 (sqrt(1 + zeta^2) - zeta)."""
    # Belytschko, Liu & Moran, Nonlinear Finite Elements for Continua and Structures, sec. 6.2
    assert stability_limit("verlet", zeta) == pytest.approx(
        2.0 * (math.sqrt(1.0 + zeta ** 2) - zeta), rel=1e-6)


def test_heavy_damping_limit_is_set_by_the_damping_rate_alone():
    """For zeta >> 1 the spring no longer matters: the limit is gamma dt = 2 zeta w dt <
    const (Gear-5 about 0.16, Verlet 2), so w dt falls like 1/zeta with no floor."""
    for scheme, rate in (("gear5", 0.16), ("verlet", 2.0)):
        rates = [2.0 * z * stability_limit(scheme, z) for z in (20.0, 100.0, 300.0)]
        assert max(rates) / min(rates) < 1.01
        assert rates[-1] == pytest.approx(rate, rel=0.03)


def test_packing_bound_sums_the_rates_of_coordination_contacts():
    """dt auto of a heavily damped scene keeps COORDINATION contacts' summed damping rate
    inside the scheme's range, far below the single contact's bound."""
    for scheme, rate in (("gear5", 0.1633), ("verlet", 2.0)):
        sc = Scene.from_mapping({"contact": {"damping_normal": 2.0e5},
                                 "integrator": {"scheme": scheme}})
        p = generate.particles(sc)
        ts = time_scales(sc, p["position"], p["velocity"], p["radius"], p["mass"])
        assert ts.bound * 2.0e5 == pytest.approx(rate, rel=0.01)
        assert ts.packing_bound * COORDINATION * 2.0e5 == pytest.approx(rate, rel=0.01)
        assert Engine(sc, p).dt == pytest.approx(ts.packing_bound, rel=1e-12)


# ---------------------------------------------------------------- the bounds in real runs

R = 0.03
H0 = 0.1 * R         # overlap with each of the two walls at the centre
DELTA = 0.2 * H0     # initial displacement: the sphere stays in contact with both walls


def squeezed_sphere(explicit_scene, scheme, zeta):
    """A sphere pressed between the z_min and z_max walls (overlap H0 each), displaced by DELTA:
    a linear oscillator z'' = -(2k/m) z - 2 gamma_n z', w^2 = 2 kn_coef R/m, zeta = gamma_n/w."""
    material = Scene.from_mapping({}).material
    m = material.density * 4.0 / 3.0 * math.pi * R ** 3
    w = math.sqrt(2.0 * kn_coef(material) * R / m)
    sc = explicit_scene([[0.3, 0.3, R - H0 + DELTA]], R, overlap_tolerance=0.2,
                        box={"lower": [0.0, 0.0, 0.0], "upper": [0.7, 0.6, 2 * R - 2 * H0],
                             "walls": ["z_min", "z_max"]},
                        contact={"alpha": 1, "friction": 0.0, "damping_normal": zeta * w},
                        integrator={"scheme": scheme})
    return sc, w


def largest_displacement(scene, dt, n_steps):
    """Run ``n_steps`` of ``dt`` (forced); the largest |z - z_centre|/DELTA seen every 97 steps
    (stopping once it passes 5, where contact with a wall is lost), or inf if the guard
    stopped the run."""
    eng = Engine(scene, generate.particles(scene), dt=dt)
    seen = [0.0]

    def probe(e):
        a = abs(e.particles.pos[0, 2] - (R - H0)) / DELTA
        seen.append(a if np.isfinite(a) else math.inf)
        return seen[-1] > 5.0

    try:
        eng.run(n_steps * dt, 97 * dt, probe)
    except InstabilityError:
        return math.inf
    return max(seen)


CASES = [("gear5", 0.0), ("gear5", 0.1), ("gear5", 0.5), ("verlet", 0.0), ("verlet", 0.1)]


@pytest.mark.parametrize("scheme, zeta", CASES)
def test_engine_stable_just_below_bound(explicit_scene, scheme, zeta):
    """At w dt = 0.9 of the stability limit the Engine's oscillation never grows."""
    sc, w = squeezed_sphere(explicit_scene, scheme, zeta)
    dt = 0.9 * stability_limit(scheme, zeta) / w
    assert largest_displacement(sc, dt, 200_000) <= 1.01


@pytest.mark.parametrize("scheme, zeta", CASES)
def test_engine_unstable_above_bound(explicit_scene, scheme, zeta):
    """At w dt = 1.3 times the stability limit the oscillation grows until contact is lost."""
    sc, w = squeezed_sphere(explicit_scene, scheme, zeta)
    dt = 1.3 * stability_limit(scheme, zeta) / w
    assert largest_displacement(sc, dt, 200_000) > 5.0


# ---------------------------------------------------------------- explicit dt refused


def two_sphere_scene(scheme, dt, friction=0.0):
    """Two of the paper's spheres (R = 0.030 and 0.035 m) apart above the floor, Hooke with
    damping."""
    return Scene.from_mapping({
        "particles": {"explicit": {"position": [[0.2, 0.3, 0.1], [0.4, 0.3, 0.1]],
                                   "radius": [0.030, 0.035]}},
        "box": {"walls": ["z_min"]},
        "contact": {"alpha": 1, "friction": friction, "damping_normal": 60.0},
        "integrator": {"scheme": scheme, "dt": dt}})


def hooke_bound(scene, radius):
    """Stability bound (s) of the stiffest Hooke contact: smallest m/R (the smallest sphere
    against its twin or a wall), w^2 = kn_coef R/m, zeta = gamma_n/(2 w)."""
    r = min(radius)
    m = scene.material.density * 4.0 / 3.0 * math.pi * r ** 3
    w = math.sqrt(kn_coef(scene.material) * r / m)
    return stability_limit(scene.integrator.scheme, 0.5 * scene.contact.damping_normal / w) / w


@pytest.mark.parametrize("scheme", SCHEMES)
def test_explicit_dt_above_bound_is_refused(scheme):
    """An explicit dt above the stability bound raises TimeStepError naming the key and the
    bound."""
    bound = hooke_bound(two_sphere_scene(scheme, "auto"), [0.030, 0.035])
    sc = two_sphere_scene(scheme, 1.1 * bound)
    with pytest.raises(TimeStepError) as info:
        Engine(sc, generate.particles(sc))
    message = str(info.value)
    assert "integrator.dt" in message
    numbers = [float(x) for x in re.findall(r"\d+(?:\.\d*)?(?:[eE][-+]?\d+)?", message)]
    assert any(abs(x / bound - 1.0) < 1e-3 for x in numbers if x > 0), message


@pytest.mark.parametrize("scheme", SCHEMES)
def test_explicit_dt_below_bound_is_used(scheme):
    """An explicit dt below the stability bound is accepted and used as given."""
    bound = hooke_bound(two_sphere_scene(scheme, "auto"), [0.030, 0.035])
    sc = two_sphere_scene(scheme, 0.9 * bound)
    assert Engine(sc, generate.particles(sc)).dt == 0.9 * bound


# ---------------------------------------------------------------- dt auto


@pytest.mark.parametrize("friction", [0.0, 0.3])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_auto_dt_of_paper_scene(scheme, friction):
    """dt auto = dt_fraction pi/w_d of the smallest pair,
    w_d^2 = kn_coef R_ij/m_ij - gamma_n^2/4."""
    sc = Scene.from_mapping({"contact": {"friction": friction},
                             "integrator": {"scheme": scheme}})
    particles = generate.particles(sc)
    i = int(np.argmin(particles["radius"]))
    r, m = particles["radius"][i], particles["mass"][i]
    r_ij, m_ij = r / 2.0, m / 2.0
    w0 = math.sqrt(kn_coef(sc.material) * r_ij / m_ij)
    gamma = sc.contact.damping_normal
    t_c = math.pi / math.sqrt(w0 ** 2 - gamma ** 2 / 4.0)
    dt = Engine(sc, particles).dt
    assert dt == pytest.approx(sc.integrator.auto_fraction * t_c, rel=1e-9)
    assert dt < stability_limit(scheme, gamma / (2.0 * w0)) / w0


@pytest.mark.parametrize("scheme", SCHEMES)
def test_auto_dt_of_paper_scene_hertz(scheme):
    """Hertz dt auto = dt_fraction t_c of the shortest contact: two smallest spheres at
    max_impact_velocity."""
    # t_c = 2 (h_max/v) int_0^1 dx/sqrt(1 - x^2.5) ~ 2.87 (m*^2/(R* E*^2 v))^0.2 is shortest for
    # two of the smallest spheres (m* = m/2, R* = R/2: m*^2/R* = m^2/(2R)), not for a sphere on a
    # wall (m^2/R), by 2^(-1/5)
    v = 1.0
    sc = Scene.from_mapping({"contact": {"alpha": 1.5},
                             "integrator": {"scheme": scheme, "max_impact_velocity": v}})
    particles = generate.particles(sc)
    i = int(np.argmin(particles["radius"]))
    r_star, m_star = particles["radius"][i] / 2.0, particles["mass"][i] / 2.0
    e_star = sc.material.youngs_modulus / (2.0 * (1.0 - sc.material.poisson_ratio ** 2))
    h_max = (15.0 * m_star * v ** 2 / (16.0 * e_star * math.sqrt(r_star))) ** 0.4
    t_c = 2.0 * quad(lambda x: 1.0 / math.sqrt(1.0 - x ** 2.5), 0.0, 1.0)[0] * h_max / v
    eng = Engine(sc, particles)
    # the 2.87 of docs/formulas.md is the rounded 2.868 of this integral: 0.1 % either way
    assert eng.time_scales.contact_period == pytest.approx(t_c, rel=2e-3)
    assert eng.dt == min(sc.integrator.auto_fraction * eng.time_scales.contact_period,
                         eng.time_scales.packing_bound)
    assert eng.dt == auto_dt(sc, eng.time_scales)


def test_auto_step_aligned_to_the_sample_interval():
    """With ``align`` the auto step is the largest whole fraction of the interval not above
    the auto step; an explicit dt is left alone."""
    sc = Scene.from_mapping({})
    p = generate.particles(sc)
    free = Engine(sc, p).dt
    for interval in (0.1, 0.01, 0.0123):
        dt = Engine(sc, p, align=interval).dt
        n = interval / dt
        assert abs(n - round(n)) < 1e-9 and dt <= free < interval / (round(n) - 1)
    given = sc.updated({"integrator": {"dt": 1e-4}})
    assert Engine(given, p, align=0.0123).dt == 1e-4
