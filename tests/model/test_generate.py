"""Tests for granular.model.generate: the paper's grid generation (section 3.2) and explicit
particles.

Every expectation is computed independently here (cell centres by hand, closed-form volumes,
distribution tests) and never copied from a run of the code.
"""

import itertools
import math

import numpy as np
import pytest
from scipy import stats
from scipy.spatial import cKDTree

from granular.model import generate
from granular.model.scene import Scene

PAPER = Scene.from_mapping({})   # the defaults are the paper's frictionless scene


def scene(**particles):
    """The paper scene with some ``particles`` keys overridden."""
    return PAPER.updated({"particles": particles})


@pytest.fixture(scope="module")
def paper():
    return generate.particles(PAPER)


# ------------------------------------------------------------------------- positions


def test_paper_scene_is_the_papers():
    """The default scene is the paper's: 1980 particles, 0.1 m cells, 0.7 x 0.6 m footprint."""
    p = PAPER.particles
    assert (p.count, p.cell_size, p.radius_min, p.radius_max) == (1980, 0.1, 0.030, 0.035)
    assert PAPER.box.lower == (0.0, 0.0, 0.0)
    assert PAPER.box.upper[:2] == (0.7, 0.6) and PAPER.box.upper[2] is None


def test_shapes_and_dtypes(paper):
    """All arrays are float64, contiguous, (N, 3) or (N,) with N = count."""
    n = PAPER.particles.count
    for key, shape in (("position", (n, 3)), ("velocity", (n, 3)), ("angular_velocity", (n, 3)),
                       ("radius", (n,)), ("mass", (n,))):
        a = paper[key]
        assert a.shape == shape, key
        assert a.dtype == np.float64, key
        assert a.flags.c_contiguous, key


def test_every_particle_sits_at_a_distinct_cell_centre(paper):
    """Each particle is at the centre of its own 0.1 m cell of the 7 x 6 footprint above the
    floor."""
    pos = paper["position"]
    cell = 0.1
    idx = pos / cell - 0.5                      # integer cell indices if at a centre
    np.testing.assert_allclose(idx, np.round(idx), atol=1e-9)
    idx = np.round(idx).astype(int)
    assert idx[:, 0].min() == 0 and idx[:, 0].max() == 6      # 7 cells along x (0.7 m)
    assert idx[:, 1].min() == 0 and idx[:, 1].max() == 5      # 6 cells along y (0.6 m)
    assert idx[:, 2].min() == 0                               # bottom layer touches the floor cell
    assert len({tuple(r) for r in idx}) == len(idx)           # one particle per cell


def test_layers_fill_from_the_bottom(paper):
    """1980 particles = 47 full layers of 42 plus 6 in layer 48, filled layer by layer in order."""
    layer = np.round(paper["position"][:, 2] / 0.1 - 0.5).astype(int)
    counts = np.bincount(layer)
    assert divmod(1980, 42) == (47, 6)
    assert len(counts) == 48
    assert (counts[:47] == 42).all() and counts[47] == 6
    assert (np.diff(layer) >= 0).all()           # layer by layer: no particle below an earlier one
    np.testing.assert_allclose(np.unique(paper["position"][:, 2]), (np.arange(48) + 0.5) * 0.1,
                               rtol=0, atol=1e-12)


def test_cell_order_is_x_fastest_then_y_then_z(paper):
    """Particle k sits in cell (k % 7, (k // 7) % 6, k // 42), as the module docstring states."""
    k = np.arange(1980)
    expected = np.column_stack([(k % 7 + 0.5) * 0.1, ((k // 7) % 6 + 0.5) * 0.1,
                                (k // 42 + 0.5) * 0.1])
    np.testing.assert_allclose(paper["position"], expected, rtol=0, atol=1e-12)


def test_grid_follows_the_box_corner_and_cell_size():
    """An offset box and another cell size: centres at lower + (i + 1/2) c, whole cells only."""
    s = Scene.from_mapping({
        "particles": {"count": 23, "cell_size": 0.12, "radius_min": 0.02, "radius_max": 0.05},
        "box": {"lower": [-0.3, 0.25, 1.5], "upper": [0.1, 0.65, None]},
    })
    pos = generate.particles(s)["position"]
    # 0.4 / 0.12 = 3.33 -> 3 whole cells along x and along y: 9 per layer
    expected = [(-0.3 + (ix + 0.5) * 0.12, 0.25 + (iy + 0.5) * 0.12, 1.5 + (iz + 0.5) * 0.12)
                for iz, iy, ix in itertools.product(range(3), range(3), range(3))][:23]
    np.testing.assert_allclose(pos, expected, rtol=0, atol=1e-12)


def test_count_not_a_multiple_of_a_layer_and_single_particle():
    """A single particle goes to the first cell above the floor; 43 fills one layer and one more."""
    one = generate.particles(scene(count=1))["position"]
    np.testing.assert_allclose(one, [[0.05, 0.05, 0.05]], atol=1e-12)
    pos = generate.particles(scene(count=43))["position"]
    assert np.isclose(pos[:42, 2], 0.05).all() and np.isclose(pos[42, 2], 0.15)


def test_no_overlaps_between_particles_or_with_walls(paper):
    """No two generated particles overlap, and none crosses the floor or the lateral walls."""
    pos, r = paper["position"], paper["radius"]
    tree = cKDTree(pos)
    pairs = tree.query_pairs(2 * r.max() + 1e-9, output_type="ndarray")
    if len(pairs):
        i, j = pairs.T
        assert (np.linalg.norm(pos[i] - pos[j], axis=1) >= r[i] + r[j]).all()
    # brute force on the first three layers as a cross-check of the tree
    m = 126
    d = np.linalg.norm(pos[:m, None] - pos[None, :m], axis=2)
    reach = r[:m, None] + r[None, :m]
    off = ~np.eye(m, dtype=bool)
    assert (d[off] > reach[off]).all()
    assert (pos[:, 2] - r > 0).all()
    assert (pos[:, 0] - r > 0).all() and (0.7 - pos[:, 0] - r > 0).all()
    assert (pos[:, 1] - r > 0).all() and (0.6 - pos[:, 1] - r > 0).all()


# ---------------------------------------------------------------------------- radii, mass


def test_radii_uniform_in_range(paper):
    """Radii lie in [R_min, R_max], have the uniform mean and pass a KS test for uniformity."""
    r = paper["radius"]
    lo, hi = 0.030, 0.035
    assert r.min() >= lo and r.max() <= hi
    # mean of U(lo, hi): (lo+hi)/2, standard error (hi-lo)/sqrt(12 N)
    se = (hi - lo) / math.sqrt(12 * len(r))
    assert abs(r.mean() - 0.5 * (lo + hi)) < 5 * se
    assert stats.kstest(r, "uniform", args=(lo, hi - lo)).pvalue > 1e-3
    # they really vary (not all one value) and span most of the range
    assert r.max() - r.min() > 0.9 * (hi - lo)


def test_equal_radius_bounds_give_one_radius():
    """radius_min == radius_max gives that radius for every particle."""
    r = generate.particles(scene(count=50, radius_min=0.032, radius_max=0.032))["radius"]
    np.testing.assert_array_equal(r, np.full(50, 0.032))


def test_total_mass_is_exact_and_masses_scale_with_volume(paper):
    """With total_mass the masses sum to it and are one density times the sphere volumes."""
    m, r = paper["mass"], paper["radius"]
    assert math.isclose(m.sum(), 143.7, rel_tol=1e-12)
    rho = m / (4.0 / 3.0 * math.pi * r ** 3)
    np.testing.assert_allclose(rho, rho[0], rtol=1e-12)
    # the implied density is 143.7 kg over the solid volume, not the nominal 500 kg/m^3
    assert math.isclose(rho[0], 143.7 / (4.0 / 3.0 * math.pi * (r ** 3).sum()), rel_tol=1e-12)


def test_density_used_as_is_without_total_mass():
    """total_mass null: every mass is density * 4/3 pi R^3 with the scene's density."""
    s = PAPER.updated({"particles": {"count": 200, "total_mass": None},
                       "material": {"density": 1234.5}})
    p = generate.particles(s)
    np.testing.assert_allclose(p["mass"], 1234.5 * 4.0 / 3.0 * math.pi * p["radius"] ** 3,
                               rtol=1e-14)


def test_explicit_particles_keep_density_and_values():
    """Explicit particles are copied as given and keep the density, whatever total_mass says."""
    s = Scene.from_mapping({
        "particles": {"total_mass": 99.0, "explicit": {
            "position": [[0.1, 0.1, 0.05], [0.3, 0.2, 0.05]], "radius": [0.05, 0.04],
            "velocity": [[1.0, 0.0, 0.0], [0.0, -2.0, 0.5]],
            "angular_velocity": [[0.0, 0.0, 3.0], [0.0, 0.0, 0.0]]}},
        "material": {"density": 800.0},
    })
    p = generate.particles(s)
    np.testing.assert_array_equal(p["position"], [[0.1, 0.1, 0.05], [0.3, 0.2, 0.05]])
    np.testing.assert_array_equal(p["velocity"], [[1.0, 0.0, 0.0], [0.0, -2.0, 0.5]])
    np.testing.assert_array_equal(p["angular_velocity"], [[0.0, 0.0, 3.0], [0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(p["radius"], [0.05, 0.04])
    np.testing.assert_allclose(p["mass"], 800.0 * 4.0 / 3.0 * math.pi * np.array([0.05, 0.04]) ** 3,
                               rtol=1e-14)


# ------------------------------------------------------------------------------ velocities


def test_speeds_uniform_in_zero_to_max(paper):
    """Speeds lie in [0, max_speed] and are uniform on it (KS test); no initial spin."""
    speed = np.linalg.norm(paper["velocity"], axis=1)
    assert speed.min() >= 0.0 and speed.max() <= 0.3 * (1 + 1e-12)
    assert stats.kstest(speed, "uniform", args=(0.0, 0.3)).pvalue > 1e-3
    assert abs(speed.mean() - 0.15) < 5 * 0.3 / math.sqrt(12 * len(speed))
    np.testing.assert_array_equal(paper["angular_velocity"], 0.0)


def test_zero_max_speed_gives_rest():
    """max_speed 0: all particles start at rest (and nothing becomes NaN)."""
    v = generate.particles(scene(count=30, max_speed=0.0))["velocity"]
    np.testing.assert_array_equal(v, 0.0)


def test_directions_isotropic():
    """Directions are isotropic: mean direction ~ 0, each component uniform on [-1, 1]
    (Archimedes)."""
    s = PAPER.updated({"particles": {"count": 20000}, "box": {"upper": [10.0, 10.0, None]}})
    v = generate.particles(s)["velocity"]
    u = v / np.linalg.norm(v, axis=1)[:, None]
    n = len(u)
    # each component of an isotropic unit vector has variance 1/3
    assert np.abs(u.mean(axis=0)).max() < 5 / math.sqrt(3 * n)
    for d in range(3):
        assert stats.kstest(u[:, d], "uniform", args=(-1.0, 2.0)).pvalue > 1e-3, d
    # no preferred hemisphere along any axis
    assert np.abs((u > 0).mean(axis=0) - 0.5).max() < 5 * 0.5 / math.sqrt(n)
    # the second moments are isotropic too: <u u^T> = I/3
    np.testing.assert_allclose(u.T @ u / n, np.eye(3) / 3, atol=5 / math.sqrt(n))


# ---------------------------------------------------------------------------- seeds


def test_same_seed_identical_arrays():
    """The same seed gives bit-for-bit identical particles."""
    a = generate.particles(scene(seed=7))
    b = generate.particles(scene(seed=7))
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_different_seed_different_particles():
    """A different seed changes radii and velocities (not the grid positions)."""
    a = generate.particles(scene(seed=7))
    b = generate.particles(scene(seed=8))
    np.testing.assert_array_equal(a["position"], b["position"])
    assert not np.any(a["radius"] == b["radius"])
    assert not np.array_equal(a["velocity"], b["velocity"])
    assert not np.array_equal(a["mass"], b["mass"])
