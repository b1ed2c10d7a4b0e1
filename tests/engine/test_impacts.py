"""Single contacts against closed forms: damped Hooke and undamped Hertz impacts, a sphere
resting on the floor, and a sphere sliding into rolling on a frictional floor.

Every expected value is computed here from the law of docs/physics.md ("Contact law") and the
formulas of docs/formulas.md ("Analytic impacts"), from the scene's material constants; nothing
is copied from a run.
"""

import math

import numpy as np
import pytest

# the closed forms and the readings of a sampled run are the error-against-run-time study's
from granular.studies.error_vs_runtime.closed_forms import hertz_theory, sphere_mass
from granular.studies.error_vs_runtime.measure import contact_times, parabola_peak

SCHEMES = ["gear5", "verlet"]
R = 0.03                       # m, the paper's smallest radius
SPEED = 1.0                    # m/s, approach speed of every impact
GAP = 0.0013                   # m, initial gap: contact starts between two steps
AXIS = np.array([1.0, 2.0, 2.0]) / 3.0   # an oblique line of centres for the pair impacts


def kn_coef(material):
    """(2/3) E/(1 - nu^2) (Pa): Hooke k = kn_coef R_ij, Hertz F = kn_coef sqrt(R_ij) h^1.5.
    Written out from docs/physics.md, not taken from granular.model.materials: the engine's
    law is what these tests check."""
    return 2.0 / 3.0 * material.youngs_modulus / (1.0 - material.poisson_ratio ** 2)


def impact_scene(explicit_scene, target, scheme, contact):
    """Two equal spheres approaching head-on along AXIS, or one falling onto the z_min wall
    (gravity off); both at the relative speed SPEED. Returns (scene, m_ij, R_ij)."""
    if target == "pair":
        x0 = np.array([0.1, 0.2, 0.3])
        position = [x0, x0 + (2 * R + GAP) * AXIS]
        velocity = [0.5 * SPEED * AXIS, -0.5 * SPEED * AXIS]
        box = {"walls": []}
    else:
        position = [[0.2, 0.3, R + GAP]]
        velocity = [[0.0, 0.0, -SPEED]]
        box = {"lower": [0.0, 0.0, 0.0], "upper": [0.7, 0.6, None], "walls": ["z_min"]}
    sc = explicit_scene(position, R, velocity=velocity, box=box, contact=contact,
                        integrator={"scheme": scheme, "dt": "auto"})
    m = sphere_mass(sc.material, R)
    return sc, (0.5 * m if target == "pair" else m), (0.5 * R if target == "pair" else R)


def normal_probe(target):
    """Probe of (time, overlap h, normal relative velocity -dh/dt: positive when separating)."""
    if target == "pair":
        def probe(e):
            d = e.particles.pos[0] - e.particles.pos[1]
            dist = np.linalg.norm(d)
            return e.time, 2 * R - dist, float((e.particles.vel[0] - e.particles.vel[1]) @ d / dist)
    else:
        def probe(e):
            return e.time, R - e.particles.pos[0, 2], float(e.particles.vel[0, 2])
    return probe


# ---------------------------------------------------------------- damped Hooke impacts


@pytest.mark.parametrize("target", ["pair", "wall"])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_damped_hooke_impact(explicit_scene, sample_run, scheme, target):
    """Spring-dashpot: t_c = pi/w_d, w_d^2 = k/m_ij - gamma_n^2/4, e = exp(-gamma_n t_c/2)."""
    contact = {"alpha": 1, "friction": 0.0, "damping_normal": 60.0}
    sc, m_ij, r_ij = impact_scene(explicit_scene, target, scheme, contact)
    eng, rows = sample_run(sc, 0.03, probe=normal_probe(target))
    t, h, vn = map(np.array, zip(*rows))

    gamma = sc.contact.damping_normal
    omega_d = math.sqrt(kn_coef(sc.material) * r_ij / m_ij - gamma ** 2 / 4.0)
    t_c = math.pi / omega_d
    e = math.exp(-gamma * t_c / 2.0)
    assert eng.dt == pytest.approx(sc.integrator.auto_fraction * t_c, rel=1e-9)   # dt auto

    # Verlet's damping force uses half-step velocities and jumps to zero at separation within
    # a step: errors of order gamma_n dt ~ 0.5 %, depending on where in a step contact ends
    tol = {"gear5": 1e-3, "verlet": 5e-3}[scheme]
    t_on, t_off = contact_times(t, h)
    assert t_off - t_on == pytest.approx(t_c, rel=tol)
    assert vn[0] == pytest.approx(-SPEED, rel=1e-12)       # approaching, no force yet
    assert h[-1] < 0.0
    assert vn[-1] / SPEED == pytest.approx(e, rel=tol)     # separation speed / approach speed


# ---------------------------------------------------------------- undamped Hertz impacts


def hertz_impact(explicit_scene, sample_run, scheme, target, dt=None):
    """Run an undamped frictionless Hertz impact; returns (scene, m_ij, R_ij, t, h, vn)."""
    contact = {"alpha": 1.5, "friction": 0.0, "damping_normal": 0.0}
    sc, m_ij, r_ij = impact_scene(explicit_scene, target, scheme, contact)
    _, rows = sample_run(sc, 0.03, dt=dt, probe=normal_probe(target))
    t, h, vn = map(np.array, zip(*rows))
    return sc, m_ij, r_ij, t, h, vn


@pytest.mark.parametrize("target", ["pair", "wall"])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_undamped_hertz_impact(explicit_scene, sample_run, scheme, target):
    """Hertz: h_max = (15 m* v^2/(16 E* sqrt R*))^0.4, t_c ~ 2.87 (m*^2/(R* E*^2 v))^0.2,
    v out = v in."""
    sc, m_ij, r_ij, t, h, vn = hertz_impact(explicit_scene, sample_run, scheme, target)
    h_max, t_c, t_c_287 = hertz_theory(sc.material, m_ij, r_ij, SPEED)
    t_on, t_off = contact_times(t, h)
    assert t_off - t_on == pytest.approx(t_c_287, rel=1e-2)
    assert t_off - t_on == pytest.approx(t_c, rel=1e-3)
    assert parabola_peak(h) == pytest.approx(h_max, rel=5e-4)
    assert h[-1] < 0.0
    assert vn[-1] == pytest.approx(SPEED, rel=1e-3)


def test_gear5_beats_verlet_on_smooth_hertz_impact(explicit_scene, sample_run):
    """At equal dt Gear-5 follows a smooth Hertz contact more closely than Verlet (h_max, t_c)."""
    err = {}
    for scheme in SCHEMES:
        sc, m_ij, r_ij, t, h, vn = hertz_impact(explicit_scene, sample_run, scheme, "pair",
                                                dt=2.0e-4)
        h_max, t_c, _ = hertz_theory(sc.material, m_ij, r_ij, SPEED)
        t_on, t_off = contact_times(t, h)
        err[scheme] = (abs(parabola_peak(h) / h_max - 1.0), abs((t_off - t_on) / t_c - 1.0))
    assert err["gear5"][0] < 0.2 * err["verlet"][0]
    assert err["gear5"][1] < 0.2 * err["verlet"][1]


# ---------------------------------------------------------------- sphere at rest on the floor


@pytest.mark.parametrize("friction", [0.0, 0.3])   # the frictionless and the general kernel
@pytest.mark.parametrize("scheme", SCHEMES)
def test_sphere_resting_on_floor(explicit_scene, sample_run, scheme, friction):
    """Static balance on the floor: overlap h = m g/k with k = kn_coef R, floor loaded by -m g."""
    r, g = 0.05, 9.81
    sc = explicit_scene([[0.3, 0.2, r]], r, box={"walls": ["z_min"]}, gravity=[0.0, 0.0, -g],
                        contact={"alpha": 1, "friction": friction, "damping_normal": 60.0},
                        integrator={"scheme": scheme})
    m = sphere_mass(sc.material, r)
    h_static = m * g / (kn_coef(sc.material) * r)
    # released touching the floor at rest: a damped oscillation (gamma_n/2 = 30/s) about h_static
    eng, _ = sample_run(sc, 1.0, every=0.1)
    assert r - eng.particles.pos[0, 2] == pytest.approx(h_static, rel=1e-6)
    np.testing.assert_allclose(eng.particles.pos[0, :2], [0.3, 0.2], rtol=0, atol=1e-12)
    reaction = eng.wall_forces()
    assert reaction[4, 2] == pytest.approx(-m * g, rel=1e-6)
    np.testing.assert_allclose(reaction[4, :2], 0.0, atol=1e-12)
    mask = np.ones(6, bool)
    mask[4] = False
    assert not reaction[mask].any()


# ---------------------------------------------------------------- sliding into rolling


@pytest.mark.parametrize("scheme", SCHEMES)
def test_sliding_sphere_starts_rolling(explicit_scene, sample_run, scheme):
    """Sliding: v' = -mu g, w' = 5 mu g/(2R) until t* = 2 v0/(7 mu g), then rolling at 5 v0/7."""
    mu, g, v0 = 0.3, 9.81, 1.0
    young = 1.0e7
    material = {"youngs_modulus": young, "poisson_ratio": 0.3, "shear_modulus": young / 2.6}
    rho = 500.0
    m = rho * 4.0 / 3.0 * math.pi * R ** 3
    h_static = m * g / (2.0 / 3.0 * young / (1.0 - 0.09) * R)
    sc = explicit_scene([[0.1, 0.3, R - h_static]], R, velocity=[[v0, 0.0, 0.0]],
                        overlap_tolerance=1e-3, material=material,
                        box={"walls": ["z_min"]}, gravity=[0.0, 0.0, -g],
                        contact={"alpha": 1, "friction": mu},
                        integrator={"scheme": scheme})
    assert sphere_mass(sc.material, R) == pytest.approx(m, rel=1e-12)
    _, rows = sample_run(sc, 0.4, every=1e-3,
                         probe=lambda e: (e.time, e.particles.vel[0].copy(),
                                          e.particles.omega[0].copy(), e.particles.pos[0, 2],
                                          e.wall_forces()[4].copy()))
    t = np.array([r[0] for r in rows])
    v = np.array([r[1] for r in rows])
    w = np.array([r[2] for r in rows])
    z = np.array([r[3] for r in rows])
    floor = np.array([r[4] for r in rows])
    t_star = 2.0 * v0 / (7.0 * mu * g)

    # no bouncing, no sideways motion, spin only about +y (rolling towards +x)
    np.testing.assert_allclose(z, R - h_static, rtol=0, atol=1e-3 * h_static + 1e-12)
    np.testing.assert_allclose(v[:, 1:], 0.0, atol=1e-9)
    np.testing.assert_allclose(w[:, [0, 2]], 0.0, atol=1e-9)

    sliding = (t > 0.0) & (t < 0.9 * t_star)
    # while sliding the sphere pushes the floor down by m g and drags it forward by mu m g
    drag = np.tile([mu * m * g, 0.0, -m * g], (sliding.sum(), 1))
    np.testing.assert_allclose(floor[sliding], drag, rtol=0, atol=1e-6 * m * g)
    slope_v = np.polyfit(t[sliding], v[sliding, 0], 1)[0]
    slope_w = np.polyfit(t[sliding], w[sliding, 1], 1)[0]
    assert slope_v == pytest.approx(-mu * g, rel=1e-6)
    # lever R, to O(h/R) ~ 1e-4 (the wall contact point sits on the floor plane)
    assert slope_w == pytest.approx(5.0 * mu * g / (2.0 * R), rel=1e-3)

    # transition: the slip velocity of the contact point, v - w R, first reaches zero
    slip = v[:, 0] - w[:, 1] * R
    k = int(np.argmax(slip <= 0.0))
    assert k > 0
    t_cross = t[k - 1] + (t[k] - t[k - 1]) * slip[k - 1] / (slip[k - 1] - slip[k])
    assert t_cross == pytest.approx(t_star, rel=5e-3)

    rolling = t > 3.0 * t_star
    assert v[-1, 0] == pytest.approx(5.0 / 7.0 * v0, rel=1e-2)
    np.testing.assert_allclose(w[rolling, 1] * R, v[rolling, 0], rtol=1e-2)


# ---------------------------------------------------------------- after the contact


SMALLEST_NORMAL = np.finfo(float).tiny


def test_gear5_derivatives_after_a_bounce_never_go_subnormal(explicit_scene, sample_run):
    """After a sphere leaves the floor (frictional, oblique, spinning), Gear-5's corrector
    makes the 3rd-5th derivatives decay towards zero without reaching it; left alone they
    become subnormal numbers, which the CPU runs in slow microcode. They are flushed to zero
    once negligible: none is subnormal over the free flight, and the flight stays the exact
    parabola of constant acceleration (gravity off here: a straight line, the spin kept)."""
    sc = explicit_scene([[0.2, 0.3, R + GAP]], R, velocity=[[0.3, 0.0, -SPEED]],
                        angular_velocity=[[0.0, 5.0, 0.0]],
                        box={"lower": [0.0, 0.0, 0.0], "upper": [0.7, 0.6, None],
                             "walls": ["z_min"]},
                        contact={"friction": 0.3},
                        integrator={"scheme": "gear5", "dt": "auto"})

    def probe(e):
        d = np.concatenate([getattr(e.particles, k).ravel()
                            for k in ("d3", "d4", "d5", "o3", "o4", "o5")])
        tiny = int(np.count_nonzero((d != 0.0) & (np.abs(d) < SMALLEST_NORMAL)))
        return (e.time, e.particles.pos[0].copy(), e.particles.vel[0].copy(),
                e.particles.omega[0].copy(), tiny)

    eng, out = sample_run(sc, 2.0, every=None, probe=probe)
    t = np.array([o[0] for o in out])
    z = np.array([o[1][2] for o in out])
    assert sum(o[4] for o in out) == 0
    free = np.flatnonzero((z > R + 1e-4) & (t > t[np.argmin(z)]))
    assert len(free) > 4000                              # a long flight, after the contact
    k0 = free[1000]          # the corrector's transient of the contact's end has died out
    for k in free[1000::500]:                            # uniform motion, spin unchanged
        np.testing.assert_allclose(out[k][1], out[k0][1] + out[k0][2] * (t[k] - t[k0]),
                                   rtol=0, atol=1e-12)
        np.testing.assert_array_equal(out[k][3], out[k0][3])
