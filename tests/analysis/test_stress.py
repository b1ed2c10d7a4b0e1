"""Eq. 1 and Eq. 2 against closed forms, equilibrium and the whole-box averaging identity."""

import numpy as np
import pytest

from granular.analysis import stress
from granular.engine import runs
from granular.engine.engine import Engine
from granular.model import generate
from granular.model.scene import WALL_LABELS, Scene


def cubic_lattice_state(n, r, p):
    """Simple cubic lattice of n^3 touching spheres (radius r) in a box [0, 2rn]^3 pressed by
    all six walls at pressure p: every contact carries f = p (2r)^2. No gravity."""
    a = 2 * r
    idx = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    pos = (idx + 0.5) * a
    f = p * a * a
    first, second, force, point = [], [], [], []
    lookup = {tuple(k): m for m, k in enumerate(idx)}
    for m, k in enumerate(idx):
        for ax in range(3):
            e = np.eye(3)[ax]
            up = tuple(k + e.astype(int))
            if up in lookup:            # pair (m, up): force on m from up points from up to m
                first.append(m)
                second.append(lookup[up])
                force.append(-f * e)
                point.append(pos[m] + r * e)
            if k[ax] == 0:              # wall at the lower side pushes +e
                first.append(m)
                second.append(-1 - WALL_LABELS.index(f"{'xyz'[ax]}_min"))
                force.append(f * e)
                point.append(pos[m] - r * e)
            if k[ax] == n - 1:
                first.append(m)
                second.append(-1 - WALL_LABELS.index(f"{'xyz'[ax]}_max"))
                force.append(-f * e)
                point.append(pos[m] + r * e)
    state = dict(position=pos, radius=np.full(len(pos), r), contact_first=np.array(first),
                 contact_second=np.array(second), contact_force=np.array(force),
                 contact_point=np.array(point), wall_labels=list(WALL_LABELS),
                 wall_position=np.array([0, n * a] * 3, float))
    wall_force = np.zeros((6, 3))
    for fi, s in zip(force, second):
        if s < 0:
            wall_force[-1 - s] -= fi
    return state, wall_force


def test_eq1_cubic_lattice_recovers_hydrostatic_pressure():
    """Eq. 1 on a static cubic lattice under wall pressure p is diag(-p, -p, -p), no shear."""
    p = 1234.5
    state, _ = cubic_lattice_state(5, 0.01, p)
    np.testing.assert_allclose(stress.eq1(state), -p * np.eye(3), atol=1e-9 * p)


def test_eq2_cubic_lattice_recovers_pressure():
    """Eq. 2 from the wall reactions of the same lattice is (-p, -p, -p)."""
    p = 987.0
    state, wall_force = cubic_lattice_state(4, 0.02, p)
    lower, upper = stress.box_bounds(state)
    np.testing.assert_allclose(stress.eq2(wall_force, lower, upper), [-p] * 3, rtol=1e-12)


def test_eq1_is_translation_invariant():
    """Moving the whole lattice does not change Eq. 1 (levers are relative to the centres)."""
    state, _ = cubic_lattice_state(3, 0.01, 100.0)
    moved = dict(state, position=state["position"] + 7.3,
                 contact_point=state["contact_point"] + 7.3,
                 wall_position=state["wall_position"] + np.array([7.3, 7.3] * 3))
    np.testing.assert_allclose(stress.eq1(moved), stress.eq1(state), atol=1e-9)


def test_eq1_keeps_asymmetry_of_unbalanced_torques():
    """A single tangential contact force gives an asymmetric tensor with the paper's index order
    (first index force, second lever)."""
    state = dict(position=np.array([[0.0, 0, 0]]), radius=np.array([1.0]),
                 contact_first=np.array([0]), contact_second=np.array([-5]),
                 contact_force=np.array([[2.0, 0, 0]]), contact_point=np.array([[0, 0, -1.0]]),
                 wall_labels=[], wall_position=np.zeros(0))
    s = stress.eq1(state, volume=1.0)
    assert s[0, 2] == pytest.approx(-2.0) and s[2, 0] == 0.0


def _pressed_box_scene(mu):
    """27 spheres on a jittered lattice, slightly too big for a closed box: compressed by the
    six walls, no gravity."""
    rng = np.random.default_rng(3)
    a, r = 0.1, 0.052
    idx = np.stack(np.meshgrid(*[np.arange(3)] * 3, indexing="ij"), -1).reshape(-1, 3)
    pos = (idx + 0.5) * a + rng.uniform(-0.002, 0.002, (27, 3))
    return Scene.from_mapping({
        "particles": {"explicit": {"position": pos.tolist(), "radius": r,
                                   "overlap_tolerance": 1.0}},
        "box": {"lower": [0, 0, 0], "upper": [0.3, 0.3, 0.3], "walls": list(WALL_LABELS)},
        "gravity": [0, 0, 0],
        "contact": {"friction": mu, "damping_normal": 100.0, "damping_tangential": 50.0},
        "material": {"youngs_modulus": 1.0e6, "shear_modulus": 0.4e6}})


def boundary_form(state, gravity):
    """Eq. 1 times V from the boundary alone, for a static state: pair contacts cancel, so
    sum_wall F (x) x_c + sum_p m_p g (x) x_p (force index first)."""
    wall = state["contact_second"] < 0
    f, c = state["contact_force"][wall], state["contact_point"][wall]
    return (f[:, :, None] * c[:, None, :]).sum(0) + np.einsum(
        "p,i,pj->ij", state["mass"], np.asarray(gravity, float), state["position"])


def test_eq1_equals_eq2_for_frictionless_assembly_pressed_by_walls():
    """Without gravity and friction, a static assembly pressed by walls has Eq. 1 normal
    stresses equal to Eq. 2's and a symmetric Eq. 1, to the accuracy of its equilibrium."""
    sc = _pressed_box_scene(0.0)
    eng = Engine(sc, generate.particles(sc))
    eng.run(1.5, 0.5)
    state = eng.full_state()
    lower, upper = stress.box_bounds(state)
    s1 = stress.eq1(state)
    s2 = stress.eq2(state["wall_force"], lower, upper)
    assert eng.ke < 1e-12
    np.testing.assert_allclose(np.diag(s1), s2, rtol=1e-9)
    assert np.abs(s1 - s1.T).max() < 1e-9 * np.abs(np.diag(s1)).max()
    assert (s2 < 0).all()


def test_eq1_of_frictional_assembly_is_its_boundary_integral():
    """With friction the walls' shear tractions enter Eq. 1 too: at rest, Eq. 1 equals the
    boundary form sum_wall F (x) x_c exactly, is symmetric, and its normal components stay
    within a few per cent of Eq. 2's."""
    sc = _pressed_box_scene(0.3)
    eng = Engine(sc, generate.particles(sc))
    eng.run(1.5, 0.5)
    state = eng.full_state()
    lower, upper = stress.box_bounds(state)
    s1 = stress.eq1(state)
    v = np.prod(upper - lower)
    np.testing.assert_allclose(s1 * v, boundary_form(state, sc.gravity),
                               atol=1e-9 * np.abs(s1 * v).max())
    assert np.abs(s1 - s1.T).max() < 1e-6 * np.abs(np.diag(s1)).max()
    np.testing.assert_allclose(np.diag(s1), stress.eq2(state["wall_force"], lower, upper),
                               rtol=0.05)


def _settled(mu):
    sc = Scene.from_mapping({"particles": {"count": 32, "total_mass": None},
                             "box": {"upper": [0.4, 0.2, None]},
                             "contact": {"friction": mu},
                             "settle": {"kinetic_energy_threshold": 1e-7, "window": 0.2,
                                        "max_time": 10.0, "snapshot_times": []},
                             # a sphere left rolling on the floor (no rolling resistance) or
                             # sliding (mu = 0) keeps its energy, so when 32 spheres come to
                             # rest depends on the trajectory; with this step both do by 6 s
                             "integrator": {"dt_fraction": 0.01}})
    return sc, runs.settle(sc).state


def test_whole_box_identity_of_settled_frictionless_packing():
    """At rest under gravity (no top wall), Eq. 1's sigma_33 = -(T + W z_bar/H)/A with T = 0
    and its horizontal components equal Eq. 2's (docs/formulas.md, "Averaging identities")."""
    sc, st = _settled(0.0)
    lower, upper = stress.box_bounds(st)
    area = (upper[0] - lower[0]) * (upper[1] - lower[1])
    height = upper[2] - lower[2]
    w = st["mass"].sum() * 9.81
    zbar = (st["mass"] * st["position"][:, 2]).sum() / st["mass"].sum() - lower[2]
    s1 = stress.eq1(st)
    s2 = stress.eq2(st["wall_force"], lower, upper, [1, 1, 1, 1, 1, 0])
    assert s1[2, 2] == pytest.approx(-w * zbar / height / area, rel=5e-3)
    np.testing.assert_allclose(np.diag(s1)[:2], s2[:2], rtol=5e-3)


def test_eq1_of_settled_frictional_packing_is_its_boundary_integral():
    """The same identity with wall friction, in its general static form:
    V sigma = sum_wall F (x) x_c + sum_p m_p g (x) x_p."""
    sc, st = _settled(0.3)
    lower, upper = stress.box_bounds(st)
    s1v = stress.eq1(st) * np.prod(upper - lower)
    np.testing.assert_allclose(s1v, boundary_form(st, sc.gravity),
                               atol=5e-3 * np.abs(s1v).max())


def test_vertical_balance_of_known_forces():
    """Equilibrium error and lateral fraction from hand-made wall forces."""
    wf = np.zeros((6, 3))
    wf[4, 2] = -90.0   # floor pushed down by 90 N
    wf[5, 2] = 5.0     # top pushed up by 5 N
    wf[0, 2] = -10.0   # x_min wall dragged down by 10 N (friction)
    wf[1, 2] = -4.0
    err, lat = stress.vertical_balance(wf, 100.0)
    assert lat == pytest.approx(0.14)
    assert err == pytest.approx(abs(90 - 5 + 14 - 100) / 100)


def test_lateral_wall_pressure_by_height():
    """Two wall rows in a 2 x 1 m box: 10 N on x_min at z = 0.1, 4 N on y_max at z = 0.7 (and
    a floor row that does not count); the lateral walls' perimeter is 6 m, so the bands of
    0.5 m carry 10/3 and 4/3 Pa."""
    state = {
        "position": np.array([[0.1, 0.5, 0.1], [1.0, 0.9, 0.7]]),
        "radius": np.array([0.1, 0.1]),
        "wall_labels": ["x_min", "x_max", "y_min", "y_max", "z_min"],
        "wall_position": np.array([0.0, 2.0, 0.0, 1.0, 0.0]),
        "contact_first": np.array([0, 1, 0]),
        "contact_second": np.array([-1 - WALL_LABELS.index("x_min"),
                                    -1 - WALL_LABELS.index("y_max"),
                                    -1 - WALL_LABELS.index("z_min")]),
        "contact_force": np.array([[10.0, 0, 0], [0, -4.0, 0], [0, 0, 7.0]]),
        "contact_point": np.array([[0.0, 0.5, 0.1], [1.0, 1.0, 0.7], [0.1, 0.5, 0.0]]),
    }
    np.testing.assert_allclose(stress.lateral_wall_pressure(state, [0.0, 0.5, 1.0]),
                               [10 / 6 / 0.5, 4 / 6 / 0.5])


def test_particle_moments_add_each_particles_terms_in_contact_order():
    """s_p = sum_c F^c (x) l^c, the terms added one by one: first every row's on its first
    particle, then every pair's on its second (-F). Written plainly, bit for bit, with a
    particle in several rows on both sides, a wall row and a particle without contacts."""
    rng = np.random.default_rng(3)
    n, m = 7, 40
    first = rng.integers(0, n - 1, m)
    second = np.where(rng.random(m) < 0.25, -1 - rng.integers(0, 6, m), rng.integers(0, n - 1, m))
    state = {"position": rng.normal(size=(n, 3)), "contact_first": first,
             "contact_second": second, "contact_force": rng.normal(size=(m, 3)) * 1e3,
             "contact_point": rng.normal(size=(m, 3))}
    want = np.zeros((n, 3, 3))
    pos, f, c = state["position"], state["contact_force"], state["contact_point"]
    for k in range(m):
        for a in range(3):
            for b in range(3):
                want[first[k], a, b] += f[k, a] * (c[k, b] - pos[first[k], b])
    for k in range(m):
        if second[k] >= 0:
            for a in range(3):
                for b in range(3):
                    want[second[k], a, b] += -f[k, a] * (c[k, b] - pos[second[k], b])
    got = stress.particle_moments(state)
    assert got.shape == (n, 3, 3)
    assert got.tobytes() == want.tobytes()
    assert not got[n - 1].any()
