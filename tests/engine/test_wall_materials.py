"""Walls of their own material against closed forms (docs/physics.md, "Wall materials").

The effective moduli are computed here from the law of two materials written there and
Hertz's theory, ``1/E* = (1-nu_i^2)/E_i + (1-nu_j^2)/E_j`` (a rigid wall adds 0), never from
the code's own coefficients; so are the impact's peak overlap, peak force and contact time,
and the slip time of a sphere launched sliding on a wall.
"""

import logging
import math

import numpy as np
import pytest

from granular.engine.engine import Engine
from granular.model import generate
from granular.model.materials import pair_coefficients, wall_coefficients
from granular.model.scene import WALL_LABELS, Scene, SceneError

R = 0.03                 # m
SPEED = 1.0              # m/s
GAP = 0.0013             # m: contact starts between two steps
PARTICLE = {"youngs_modulus": 3.0e5, "poisson_ratio": 0.3, "shear_modulus": 1.1e5}
Z_MIN = WALL_LABELS.index("z_min")
OTHER = {"youngs_modulus": 1.2e6, "poisson_ratio": 0.45, "shear_modulus": 4.0e5}


def e_star(wall):
    """Hertz's effective modulus (Pa) of a particle of PARTICLE on ``wall``."""
    inv = (1.0 - PARTICLE["poisson_ratio"] ** 2) / PARTICLE["youngs_modulus"]
    if not wall.get("rigid"):
        inv += (1.0 - wall["poisson_ratio"] ** 2) / wall["youngs_modulus"]
    return 1.0 / inv


def mass(radius, density=500.0):
    return density * 4.0 / 3.0 * math.pi * radius ** 3


def peak(y):
    """The vertex of the parabola through the largest sample and its neighbours."""
    k = int(np.argmax(y))
    y0, y1, y2 = y[k - 1], y[k], y[k + 1]
    return y1 + (y2 - y0) ** 2 / (8.0 * (2.0 * y1 - y0 - y2))


@pytest.mark.parametrize("wall", [{"rigid": True}, OTHER], ids=["rigid", "other material"])
def test_a_hertz_impact_on_a_wall_of_another_material(explicit_scene, sample_run, wall):
    """Undamped Hertz impact at 1 m/s on the floor: h_max = (15 m v^2/(16 E* sqrt R))^(2/5),
    F_max = (4/3) E* sqrt(R) h_max^(3/2), t_c = 2 h_max/v int_0^1 (1 - x^(5/2))^(-1/2) dx, all
    within 0.1 %; the sphere leaves at the speed it came."""
    from scipy.integrate import quad
    sc = explicit_scene([[0.2, 0.3, R + GAP]], R, velocity=[[0.0, 0.0, -SPEED]],
                        material=PARTICLE, box={"walls": ["z_min"]},
                        contact={"alpha": 1.5, "friction": 0.0, "damping_normal": 0.0},
                        wall_material=wall)
    m, es = mass(R), e_star(wall)
    h_max = (15.0 * m * SPEED ** 2 / (16.0 * es * math.sqrt(R))) ** 0.4
    f_max = 4.0 / 3.0 * es * math.sqrt(R) * h_max ** 1.5
    t_c = 2.0 * h_max / SPEED * quad(lambda x: 1.0 / math.sqrt(1.0 - x ** 2.5), 0.0, 1.0)[0]
    _, rows = sample_run(sc, 0.03, probe=lambda e: (e.time, R - e.particles.pos[0, 2],
                                                     -e.wall_forces()[Z_MIN, 2],
                                                     e.particles.vel[0, 2]))
    t, h, f, v = map(np.array, zip(*rows))
    on = np.flatnonzero(h > 0.0)
    a, b = on[0], on[-1]
    t_on = t[a - 1] + (t[a] - t[a - 1]) * (-h[a - 1]) / (h[a] - h[a - 1])
    t_off = t[b] + (t[b + 1] - t[b]) * h[b] / (h[b] - h[b + 1])
    assert peak(h) == pytest.approx(h_max, rel=1e-3)
    assert peak(f) == pytest.approx(f_max, rel=1e-3)       # the floor's reaction, Eq. 2's input
    assert t_off - t_on == pytest.approx(t_c, rel=1e-3)
    assert v[-1] == pytest.approx(SPEED, rel=1e-3)
    # the particles' own law would be softer: the test tells the two apart
    assert es / (0.75 * pair_coefficients(sc).kn) > 1.3


def test_a_sphere_slides_into_rolling_at_the_walls_friction(explicit_scene, sample_run):
    """Frictionless particles on a floor of mu_w = 0.4: slip ends at t* = 2 v0/(7 mu_w g) and
    the sphere rolls on at 5/7 v0 (the wall's friction alone makes the scene frictional)."""
    mu_w, g, v0 = 0.4, 9.81, 1.0
    young = 1.0e7
    material = {"youngs_modulus": young, "poisson_ratio": 0.3, "shear_modulus": young / 2.6}
    m = mass(R)
    h_static = m * g / (2.0 / 3.0 * young / (1.0 - 0.09) * R)
    sc = explicit_scene([[0.1, 0.3, R - h_static]], R, velocity=[[v0, 0.0, 0.0]],
                        overlap_tolerance=1e-3, material=material, box={"walls": ["z_min"]},
                        gravity=[0.0, 0.0, -g], contact={"alpha": 1, "friction": 0.0},
                        wall_material={"per_wall": {"z_min": {"friction": mu_w}}})
    assert sc.frictional
    _, rows = sample_run(sc, 0.4, every=1e-3, probe=lambda e: (
        e.time, e.particles.vel[0, 0], e.particles.omega[0, 1], e.wall_forces()[Z_MIN].copy()))
    t = np.array([r[0] for r in rows])
    v = np.array([r[1] for r in rows])
    w = np.array([r[2] for r in rows])
    floor = np.array([r[3] for r in rows])
    t_star = 2.0 * v0 / (7.0 * mu_w * g)
    sliding = (t > 0.0) & (t < 0.9 * t_star)
    np.testing.assert_allclose(floor[sliding], np.tile([mu_w * m * g, 0.0, -m * g],
                                                       (sliding.sum(), 1)),
                               rtol=0, atol=1e-6 * m * g)
    slip = v - w * R
    k = int(np.argmax(slip <= 0.0))
    t_cross = t[k - 1] + (t[k] - t[k - 1]) * slip[k - 1] / (slip[k - 1] - slip[k])
    assert t_cross == pytest.approx(t_star, rel=1e-3)
    assert v[-1] == pytest.approx(5.0 / 7.0 * v0, rel=1e-3)
    assert w[-1] * R == pytest.approx(v[-1], rel=1e-3)      # rolling without slip


def _packing(friction_lateral):
    """40 frictional particles (mu = 0.5) settled for 3 s in a 0.2 x 0.2 m box with a floor
    of mu = 0.5 and lateral walls of ``friction_lateral``. Returns the lateral walls'
    vertical loads at every sample (N), and the floor's load and the weight at the end (N)."""
    sc = Scene.from_mapping({
        "particles": {"count": 40, "total_mass": None, "seed": 3},
        "box": {"upper": [0.2, 0.2, None]},
        "contact": {"friction": 0.5},
        "wall_material": {"friction": friction_lateral, "per_wall": {"z_min": {"friction": 0.5}}},
    })
    eng = Engine(sc, generate.particles(sc))
    lateral = [WALL_LABELS.index(lb) for lb in ("x_min", "x_max", "y_min", "y_max")]
    loads = []
    eng.run(3.0, 0.05, lambda e: loads.append(e.wall_forces()[lateral, 2].copy()))
    weight = float(eng.particles.mass.sum()) * 9.81
    floor = -eng.wall_forces()[Z_MIN, 2]
    return np.array(loads), floor, weight


def test_a_frictionless_lateral_wall_carries_no_vertical_load():
    """Lateral walls of mu_w = 0 take no vertical force at any sample, although the particles
    are frictional, and the floor carries the whole weight; with walls of the particles'
    friction the same packing hangs some of its weight on them."""
    loads, floor, weight = _packing(0.0)
    assert np.all(loads == 0.0)
    assert floor == pytest.approx(weight, rel=1e-2)       # (the packing still rattles a little)
    loads_rough, floor_rough, _ = _packing(None)
    assert -loads_rough[-1].sum() > 0.02 * weight
    assert floor_rough - loads_rough[-1].sum() == pytest.approx(weight, rel=1e-2)


def test_the_particles_own_material_given_to_the_walls_is_todays_law(explicit_scene):
    """A wall of the particles' own material, given key by key, has the law the particles'
    pairs have (to rounding), and a run with it follows the default run."""
    frictional = {"friction": 0.3, "damping_normal": 60.0, "damping_tangential": 10.0}
    own = dict(PARTICLE, **frictional)
    base = Scene.from_mapping({"particles": {"count": 30, "total_mass": None},
                               "box": {"upper": [0.2, 0.2, None]}, "material": PARTICLE,
                               "contact": frictional})
    given = base.updated({"wall_material": own})
    for lb in base.wall_labels:
        np.testing.assert_allclose(wall_coefficients(given, lb), pair_coefficients(base),
                                   rtol=1e-15)
        assert wall_coefficients(base, lb) == pair_coefficients(base)
    runs = []
    for sc in (base, given):
        eng = Engine(sc, generate.particles(sc))
        eng.run(0.3, 0.1)
        runs.append((eng.particles.pos.copy(), eng.wall_forces().copy()))
    np.testing.assert_allclose(runs[1][0], runs[0][0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(runs[1][1], runs[0][1], rtol=1e-9, atol=1e-12)


def test_a_rigid_wall_shortens_the_step_and_says_so(explicit_scene, caplog):
    """Undamped Hooke: a rigid floor doubles kn, so the wall contact's period is 1/sqrt(2)
    of the pair's and dt: auto shrinks by that factor; the engine says which contact set it."""
    make = lambda wall: explicit_scene(                                  # noqa: E731
        [[0.2, 0.3, R + GAP]], R, velocity=[[0.0, 0.0, -SPEED]], box={"walls": ["z_min"]},
        contact={"alpha": 1, "friction": 0.0, "damping_normal": 0.0}, wall_material=wall)
    soft = Engine(make({}), generate.particles(make({})))
    with caplog.at_level(logging.INFO, logger="granular"):
        hard = Engine(make({"rigid": True}), generate.particles(make({"rigid": True})))
    assert hard.dt / soft.dt == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-12)
    assert hard.time_scales.stiffest.startswith("wall z_min (rigid")
    assert not soft.time_scales.wall_limited
    assert any("wall z_min (rigid)" in r.getMessage() and "stiffer" in r.getMessage()
               for r in caplog.records)


@pytest.mark.parametrize("override, key", [
    ({"rigid": True, "youngs_modulus": 2e11}, "wall_material.youngs_modulus"),
    ({"rigid": True, "per_wall": {"z_min": {"shear_modulus": 1e9}}},
     "wall_material.per_wall.z_min.shear_modulus"),
    ({"per_wall": {"z_min": {"poisson_ratio": 0.5}}}, "wall_material.per_wall.z_min.poisson_ratio"),
    ({"per_wall": {"x_min": {"frition": 0.1}}}, "wall_material.per_wall.x_min.frition"),
    ({"friction": -0.1}, "wall_material.friction"),
    ({"per_wall": {"z_max": {"rigid": True}}, "_compact": "z_min"},
     "wall_material.per_wall.z_max"),
])
def test_a_wrong_wall_material_names_the_key(override, key):
    """Unknown keys, values out of range, moduli given to a rigid wall and a material for a
    wall the scene does not have are refused, naming the key."""
    override = dict(override)
    mapping = {"wall_material": override}
    if "_compact" in override:
        mapping["compact"] = {"wall": override.pop("_compact")}
    with pytest.raises(SceneError, match=f"'{key}'"):
        Scene.from_mapping(mapping)
