"""Tests for granular.engine.neighbours: Verlet lists against brute force, history carry-over,
the rebuild criterion, and (engine level) tangential history surviving list rebuilds."""

import numpy as np
import pytest

from granular.engine import neighbours, state
from granular.engine.engine import Engine
from granular.engine.walls import WallSet
from granular.model import generate
from granular.model.scene import Scene


def brute_pairs(pos, radius, skin):
    """Every pair i < j with |x_i - x_j| < R_i + R_j + skin, by the O(N^2) definition."""
    n = len(radius)
    out = []
    for i in range(n):
        for j in range(i + 1, n):
            if np.linalg.norm(pos[i] - pos[j]) < radius[i] + radius[j] + skin:
                out.append((i, j))
    return out


def list_pairs(start, nbr):
    """The pairs (i, j) of a compressed-row list, in storage order."""
    return [(i, int(j)) for i in range(len(start) - 1) for j in nbr[start[i]:start[i + 1]]]


def check_layout(start, nbr, n):
    """Compressed-row invariants: int64, start[0] = 0, start[-1] = len(nbr), rows strictly
    increasing, j > i."""
    assert start.dtype == np.int64 and nbr.dtype == np.int64
    assert start.shape == (n + 1,)
    assert start[0] == 0 and start[-1] == len(nbr)
    assert (np.diff(start) >= 0).all()
    for i in range(n):
        row = nbr[start[i]:start[i + 1]]
        assert (np.diff(row) > 0).all(), f"row {i} not sorted: {row}"
        assert (row > i).all() and (row < n).all()


def build_and_compare(pos, radius, skin):
    pos = np.ascontiguousarray(pos, dtype=float).reshape(-1, 3)
    radius = np.ascontiguousarray(radius, dtype=float)
    start, nbr = neighbours.build(pos, radius, skin)
    check_layout(start, nbr, len(radius))
    got = list_pairs(start, nbr)
    assert got == sorted(got)                      # rows in order and sorted within
    assert got == brute_pairs(pos, radius, skin)
    return start, nbr


# ------------------------------------------------------------------------------ build


@pytest.mark.parametrize("seed", range(4))
def test_random_box_matches_brute_force(seed):
    """Random particles with mixed radii in a box: the list equals the brute-force pair set."""
    rng = np.random.default_rng(seed)
    n = 250
    pos = rng.uniform(0.0, 1.0, (n, 3))
    radius = rng.uniform(0.01, 0.05, n)
    start, nbr = build_and_compare(pos, radius, 0.02)
    assert len(nbr) > 20          # the test has pairs to find


@pytest.mark.parametrize("skin", [1e-9, 0.005, 0.3])
def test_skins_from_tiny_to_large(skin):
    """Tiny and large skins both give exactly the brute-force list."""
    rng = np.random.default_rng(11)
    pos = rng.uniform(-0.5, 0.5, (150, 3))
    build_and_compare(pos, rng.uniform(0.02, 0.06, 150), skin)


def test_polydisperse_one_big_particle():
    """One large particle among small ones: partners of the big one found at its full reach."""
    rng = np.random.default_rng(3)
    pos = rng.uniform(0.0, 2.0, (200, 3))
    radius = np.full(200, 0.01)
    radius[17] = 0.6
    start, nbr = build_and_compare(pos, radius, 0.01)
    partners = {j for i, j in list_pairs(start, nbr) if i == 17} | \
               {i for i, j in list_pairs(start, nbr) if j == 17}
    assert len(partners) > 10


def test_empty_and_single():
    """N = 0 and N = 1 give an empty list with start of length N + 1."""
    for n in (0, 1):
        start, nbr = neighbours.build(np.zeros((n, 3)), np.full(n, 0.1), 0.01)
        np.testing.assert_array_equal(start, np.zeros(n + 1))
        assert len(nbr) == 0


@pytest.mark.parametrize("distance, expected", [
    (0.5, [(0, 1)]),             # overlapping
    (0.999, [(0, 1)]),           # within the skin
    (1.0, []),                   # exactly at R_i + R_j + skin: not closer than the skin
    (1.001, []),
    (1e6, []),                   # very far apart
])
def test_two_particles(distance, expected):
    """Two particles: a pair iff |x_i - x_j| < R_i + R_j + skin (strictly)."""
    pos = np.array([[0.0, 0.0, 0.0], [distance, 0.0, 0.0]])
    radius = np.array([0.25, 0.25])
    start, nbr = neighbours.build(pos, radius, 0.5)   # reach 0.25 + 0.25 + 0.5 = 1.0 exactly
    assert list_pairs(start, nbr) == expected


def test_coincident_particles():
    """Particles at the same point are all neighbours of each other."""
    pos = np.zeros((5, 3))
    start, nbr = build_and_compare(pos, np.full(5, 0.1), 0.01)
    assert len(nbr) == 10


def test_dense_cluster_grows_the_list():
    """A tight cluster where every pair is a neighbour (more pairs than 8 N) is complete."""
    rng = np.random.default_rng(5)
    n = 120
    pos = rng.normal(0.0, 1e-3, (n, 3))
    start, nbr = build_and_compare(pos, np.full(n, 0.05), 0.001)
    assert len(nbr) == n * (n - 1) // 2


def test_clusters_spread_over_a_huge_region():
    """Clusters a million metres apart (sparse grid capped): pairs inside each cluster only."""
    rng = np.random.default_rng(9)
    centres = np.array([[0.0, 0.0, 0.0], [1e6, 0.0, 0.0], [0.0, -1e6, 3e5], [5e5, 5e5, -1e6]])
    pos = np.concatenate([c + rng.uniform(0, 0.3, (40, 3)) for c in centres])
    radius = rng.uniform(0.02, 0.04, len(pos))
    start, nbr = build_and_compare(pos, radius, 0.01)
    pairs = list_pairs(start, nbr)
    assert pairs and all(i // 40 == j // 40 for i, j in pairs)


@pytest.mark.parametrize("distance", [1e4, 1e6, 1e8])
def test_two_far_apart_particles_and_a_touching_pair(distance):
    """A particle flung far along all three axes does not break the search for the others."""
    pos = np.array([[0.0, 0.0, 0.0], [distance, distance, distance], [0.05, 0.0, 0.0]])
    build_and_compare(pos, np.full(3, 0.03), 0.003)


def test_far_outliers_with_a_packing():
    """A packing plus a few particles flung far away along each axis and at negative coordinates."""
    rng = np.random.default_rng(21)
    pos = rng.uniform(0.0, 0.5, (300, 3))
    pos[:6] = [[1e4, 0, 0], [-1e4, 0, 0], [0, 1e4, 0], [0, -3e3, 0], [0, 0, 2e4], [1e4, 1e-3, 0]]
    build_and_compare(pos, rng.uniform(0.01, 0.03, 300), 0.005)


def test_planar_and_linear_configurations():
    """Particles all in one plane or on one line (degenerate extents) are handled."""
    rng = np.random.default_rng(2)
    plane = np.column_stack([rng.uniform(0, 1, 200), rng.uniform(0, 1, 200), np.zeros(200)])
    build_and_compare(plane, np.full(200, 0.03), 0.01)
    line = np.column_stack([np.linspace(0, 3, 100), np.zeros(100), np.zeros(100)])
    start, nbr = build_and_compare(line, np.full(100, 0.01), 0.011)   # spacing 0.0303 < 0.031
    assert len(nbr) == 99


def test_paper_grid_configuration():
    """The paper's generated grid (cells of 0.1 m, R <= 0.035): neighbours only within the skin."""
    scene = Scene.from_mapping({"particles": {"count": 500}})
    p = generate.particles(scene)
    build_and_compare(p["position"], p["radius"], 0.035)   # 2R + skin ~ 0.1: some diagonal misses
    start, nbr = build_and_compare(p["position"], p["radius"], 0.0)
    assert len(nbr) == 0                                    # nothing touches on the grid


def _configurations():
    """Packings of every kind the list meets, as (name, pos, radius, skin)."""
    rng = np.random.default_rng(31)
    out = [("random box", rng.uniform(0.0, 1.0, (250, 3)), rng.uniform(0.01, 0.05, 250), 0.02),
           ("dense cluster", rng.normal(0.0, 1e-3, (120, 3)), np.full(120, 0.05), 0.001)]
    far = rng.uniform(0.0, 0.5, (300, 3))
    far[:3] = [[1e4, 0, 0], [0, -3e3, 0], [0, 0, 2e4]]
    out.append(("far outliers", far, rng.uniform(0.01, 0.03, 300), 0.005))
    p = generate.particles(Scene.from_mapping({"particles": {"count": 500}}))
    out.append(("paper grid", p["position"], p["radius"], 0.035))
    out.append(("two particles", np.array([[0.0, 0, 0], [0.05, 0, 0]]), np.full(2, 0.03), 0.0))
    return out


@pytest.mark.parametrize("n_blocks", [2, 3, 7])
def test_rows_searched_in_parallel_blocks_give_the_serial_list(n_blocks):
    """build_blocks (a rebuild on several threads) returns the very list of build: with room
    from the list itself (every block fits), from another packing's list (the blocks grow or
    shrink), and from an empty one (every block outgrows its room: the serial fallback)."""
    for name, pos, radius, skin in _configurations():
        pos = np.ascontiguousarray(pos, dtype=float)
        start, nbr = neighbours.build(pos, radius, skin)
        n = len(radius)
        moved = pos + np.random.default_rng(n).normal(0.0, 0.3 * skin + 1e-3, pos.shape)
        olds = {"own": start, "moved": neighbours.build(moved, radius, 2.0 * skin)[0],
                "empty": np.zeros(n + 1, dtype=np.int64)}
        for label, old_start in olds.items():
            got_start, got_nbr = neighbours.build_blocks(pos, radius, skin, old_start, n_blocks)
            check_layout(got_start, got_nbr, n)
            np.testing.assert_array_equal(got_start, start, err_msg=f"{name}, {label}")
            np.testing.assert_array_equal(got_nbr, nbr, err_msg=f"{name}, {label}")


# ---------------------------------------------------------------------- carry_history


def test_carry_history_keeps_common_pairs_and_zeros_new_ones():
    """A pair in both lists keeps its xi; a pair new to the list starts at zero."""
    rng = np.random.default_rng(4)
    n = 120
    pos0 = rng.uniform(0, 0.6, (n, 3))
    radius = rng.uniform(0.02, 0.04, n)
    pos1 = pos0 + rng.normal(0, 0.01, (n, 3))
    s0, j0 = neighbours.build(pos0, radius, 0.02)
    s1, j1 = neighbours.build(pos1, radius, 0.02)
    xi0 = rng.normal(size=(len(j0), 3))
    old = {pair: xi0[k] for k, pair in enumerate(list_pairs(s0, j0))}
    new_pairs = list_pairs(s1, j1)
    got = neighbours.carry_history(s0, j0, xi0, s1, j1)
    assert got.shape == (len(j1), 3)
    kept = 0
    for k, pair in enumerate(new_pairs):
        if pair in old:
            np.testing.assert_array_equal(got[k], old[pair])
            kept += 1
        else:
            np.testing.assert_array_equal(got[k], 0.0)
    assert 0 < kept < len(new_pairs)        # the configuration tests both branches


def test_carry_history_hand_made_lists():
    """Hand-made lists: shifted rows, a dropped pair and a new pair in the same row."""
    # old: 0-(1,3,4), 1-(2), 2-(); new: 0-(2,3), 1-(2), 2-(); xi of (0,3) and (1,2) carried
    old_start = np.array([0, 3, 4, 4], dtype=np.int64)
    old_j = np.array([1, 3, 4, 2], dtype=np.int64)
    old_xi = np.arange(12, dtype=float).reshape(4, 3) + 1.0
    new_start = np.array([0, 2, 3, 3], dtype=np.int64)
    new_j = np.array([2, 3, 2], dtype=np.int64)
    got = neighbours.carry_history(old_start, old_j, old_xi, new_start, new_j)
    np.testing.assert_array_equal(got, [[0, 0, 0], old_xi[1], old_xi[3]])


def test_carry_history_from_an_empty_list():
    """Everything is new when the old list is empty (the first build)."""
    new_start = np.array([0, 2, 2], dtype=np.int64)
    new_j = np.array([1, 5], dtype=np.int64)
    got = neighbours.carry_history(np.zeros(3, dtype=np.int64), np.zeros(0, dtype=np.int64),
                                   np.zeros((0, 3)), new_start, new_j)
    np.testing.assert_array_equal(got, np.zeros((2, 3)))


def test_carry_history_identity():
    """Carrying into the same list returns the history unchanged."""
    rng = np.random.default_rng(8)
    pos = rng.uniform(0, 0.4, (80, 3))
    s, j = neighbours.build(pos, np.full(80, 0.03), 0.01)
    xi = rng.normal(size=(len(j), 3))
    np.testing.assert_array_equal(neighbours.carry_history(s, j, xi, s, j), xi)


@pytest.mark.parametrize("n_blocks", [1, 2, 5])
def test_history_carried_in_parallel_blocks_is_the_serial_one(n_blocks):
    """carry_history_blocks gives carry_history's result, bit for bit, kept pairs and new."""
    rng = np.random.default_rng(12)
    n = 400
    radius = rng.uniform(0.02, 0.04, n)
    pos0 = rng.uniform(0, 0.8, (n, 3))
    pos1 = pos0 + rng.normal(0, 0.01, (n, 3))
    s0, j0 = neighbours.build(pos0, radius, 0.02)
    s1, j1 = neighbours.build(pos1, radius, 0.03)
    xi0 = rng.normal(size=(len(j0), 3))
    want = neighbours.carry_history(s0, j0, xi0, s1, j1)
    assert 0 < np.count_nonzero(want.any(axis=1)) < len(j1)     # both kinds of pair
    got = neighbours.carry_history_blocks(s0, j0, xi0, s1, j1, n_blocks)
    np.testing.assert_array_equal(got, want)


# ----------------------------------------------------------------------- needs_rebuild


def test_needs_rebuild_semantics():
    """Rebuild iff some particle may pass skin/2 from its build position within the next step."""
    skin, dt = 0.01, 1e-4
    half = 0.5 * skin
    ref = np.zeros((3, 3))
    still = np.zeros((3, 3))
    moved = np.zeros((3, 3))
    assert not neighbours.needs_rebuild(moved, ref, still, dt, skin)          # nothing moved
    moved[1, 0] = 0.99 * half
    assert not neighbours.needs_rebuild(moved, ref, still, dt, skin)          # below skin/2
    moved[1, 0] = 1.01 * half
    assert neighbours.needs_rebuild(moved, ref, still, dt, skin)              # past skin/2
    moved[1, 0] = -1.01 * half
    assert neighbours.needs_rebuild(moved, ref, still, dt, skin)              # either direction
    # a diagonal displacement counts by its length, not by its components
    moved = np.zeros((3, 3))
    moved[2] = 0.8 * half * np.ones(3)                                        # length 1.39 half
    assert neighbours.needs_rebuild(moved, ref, still, dt, skin)
    moved[2] = 0.55 * half * np.ones(3)                                       # length 0.95 half
    assert not neighbours.needs_rebuild(moved, ref, still, dt, skin)
    # measured from the reference positions, not from the origin
    ref = np.full((3, 3), 7.0)
    assert not neighbours.needs_rebuild(ref + 0.9 * half / np.sqrt(3), ref, still, dt, skin)
    assert neighbours.needs_rebuild(np.zeros((3, 3)), ref, still, dt, skin)


def test_needs_rebuild_looks_ahead_with_the_velocity():
    """A particle below skin/2 but fast enough to cross it within the next step forces a rebuild."""
    skin, dt = 0.01, 1e-4
    ref = np.zeros((2, 3))
    pos = np.zeros((2, 3))
    pos[0, 2] = 0.004                     # 1 mm short of skin/2 = 5 mm
    vel = np.zeros((2, 3))
    assert not neighbours.needs_rebuild(pos, ref, vel, dt, skin)
    vel[0, 2] = 0.001 / dt                # covers the missing millimetre in one step
    assert neighbours.needs_rebuild(pos, ref, vel, dt, skin)
    vel[:] = 0.0
    vel[1, 0] = 0.6 * skin / dt           # a particle that has not moved but could leave at once
    assert neighbours.needs_rebuild(np.zeros((2, 3)), ref, vel, dt, skin)


def test_list_valid_until_rebuild_is_asked():
    """While needs_rebuild is False, every touching pair of the moved state is in the old list."""
    rng = np.random.default_rng(13)
    n = 200
    radius = rng.uniform(0.02, 0.04, n)
    ref = rng.uniform(0, 0.5, (n, 3))
    skin = 0.01
    start, nbr = neighbours.build(ref, radius, skin)
    listed = set(list_pairs(start, nbr))
    vel = np.zeros((n, 3))
    for _trial in range(20):
        step = rng.normal(size=(n, 3))
        step *= (0.5 * skin * rng.uniform(0, 0.999, n) / np.linalg.norm(step, axis=1))[:, None]
        moved = ref + step
        assert not neighbours.needs_rebuild(moved, ref, vel, 1e-4, skin)
        touching = brute_pairs(moved, radius, 0.0)
        assert set(touching) <= listed


# ------------------------------------------------- engine: history survives rebuilds


FRICTIONAL = {
    "particles": {"count": 8, "total_mass": None, "seed": 3, "max_speed": 0.5},
    "box": {"upper": [0.2, 0.2, None]},
    "contact": {"friction": 0.5},
}


def run_frictional(skin, duration=0.5, interval=0.02):
    scene = Scene.from_mapping({**FRICTIONAL, "integrator": {"skin": skin}})
    eng = Engine(scene, generate.particles(scene))
    frames = []

    def sample(e):
        frames.append((e.particles.pos.copy(), e.particles.vel.copy(), e.particles.omega.copy(),
                       e.wall_forces()))

    eng.run(duration, interval, sample)
    return eng, frames


def test_tangential_history_survives_rebuilds():
    """A frictional packing with a tiny skin (rebuilt very often) follows the trajectory of a
    large skin."""
    small, frames_small = run_frictional(0.0005)
    large, frames_large = run_frictional(0.05)
    assert small.dt == large.dt
    assert small.n_rebuilds > 20 * large.n_rebuilds, (small.n_rebuilds, large.n_rebuilds)
    assert len(frames_small) == len(frames_large) > 10
    # friction was active: particles spin and some contacts carry tangential displacement
    assert np.abs(small.particles.omega).max() > 0.1
    xi = small.contacts()["tangential_displacement"]
    assert len(xi) and np.abs(xi).max() > 1e-6
    for (p1, v1, w1, f1), (p2, v2, w2, f2) in zip(frames_small, frames_large):
        np.testing.assert_allclose(p1, p2, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(v1, v2, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(v2).max()))
        np.testing.assert_allclose(w1, w2, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(w2).max()))
        np.testing.assert_allclose(f1, f2, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(f2).max()))
    c1, c2 = small.contacts(), large.contacts()
    for key in c1:
        np.testing.assert_allclose(c1[key], c2[key], rtol=1e-10, atol=1e-12, err_msg=key)


# ------------------------------------------------------------------------- wall mask


def test_wall_mask_marks_the_walls_within_the_skin():
    """Bit w is set exactly where the gap n_w . x - d_w - R is below the skin (a NaN position
    counts as near); the history of the slots left out is zeroed, the others' kept."""
    normal = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])      # floor z = 0, wall x = 1
    offset = np.array([0.0, -1.0])
    skin = 0.1
    radius = np.array([0.2, 0.2, 0.2, 0.2])
    #                 floor gap 0.05, x gap 0.7 | floor 0.11, x 0.099 | far | NaN
    ref = np.array([[0.1, 0.0, 0.25], [0.701, 0.0, 0.31], [0.5, 0.0, 0.5], [np.nan, 0.0, 0.5]])
    xi = np.ones((4, 2, 3))
    mask = np.full(4, -1, dtype=np.int64)
    walls = state.Walls(normal, offset, np.zeros(2), np.zeros((2, 3)), offset.copy(), offset,
                        mask, xi, np.zeros((2, 3)), np.zeros(1), np.zeros((2, 5)))
    nl = state.Neighbours(np.zeros(5, dtype=np.int64), np.zeros(0, dtype=np.int64),
                          np.zeros((0, 3)), ref, skin)
    neighbours.wall_mask(walls, nl, radius)
    assert list(mask) == [0b01, 0b10, 0b00, 0b11]
    kept = np.array([[1, 0], [0, 1], [0, 0], [1, 1]], dtype=bool)
    assert np.all(xi[kept] == 1.0) and np.all(xi[~kept] == 0.0)


def test_walls_moved_at_half_the_skin():
    """A wall moving at 2 m/s from offset 1 is flagged once it is half the skin (0.1 m) from
    where the mask was made, not before; a resting wall never."""
    def walls(speed):
        o0 = np.array([1.0, 0.0])
        return state.Walls(np.zeros((2, 3)), o0, speed, np.zeros((2, 3)), o0.copy(),
                           np.array([1.0, 0.0]), np.zeros(1, dtype=np.int64),
                           np.zeros((0, 2, 3)), np.zeros((2, 3)), np.zeros(1),
                           np.zeros((2, 5)))
    moving = walls(np.array([-2.0, 0.0]))
    assert not neighbours.walls_moved(moving, 0.0499, 0.2)
    assert neighbours.walls_moved(moving, 0.0501, 0.2)
    assert not neighbours.walls_moved(walls(np.zeros(2)), 1e6, 0.2)


@pytest.fixture(scope="module")
def small_settled():
    """12 spheres settled on the floor of a 0.2 x 0.2 m box, frictionless and mu = 0.3:
    ``{friction: (scene mapping, state)}``."""
    out = {}
    for friction in (0.0, 0.3):
        m = {"particles": {"count": 12, "radius_min": 0.030, "radius_max": 0.035,
                           "total_mass": None},
             "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.2, 0.2, None],
                     "walls": ["x_min", "x_max", "y_min", "y_max", "z_min"]},
             "contact": {"friction": friction}, "integrator": {"dt": 2e-5}}
        eng = Engine(Scene.from_mapping(m), generate.particles(Scene.from_mapping(m)))
        eng.run(1.5, 0.05)
        out[friction] = (m, eng.full_state())
    return out


@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_wall_mask_and_list_do_not_change_a_moving_wall_run(friction, small_settled):
    """A lid 1 cm above a settled packing comes down at 0.5 m/s and presses 1 cm into it:
    with a skin of 1 % of the radius (at rest, the particles trigger no rebuild: the moving
    wall must, or the frictional kernel, which reads the wall mask, would miss the lid's
    contacts) and with a skin of 3 radii (one list and mask for the whole run), the same
    bits, as the forces come from the contacts alone."""
    m, settled = small_settled[friction]
    lid = float((settled["position"][:, 2] + settled["radius"]).max()) + 0.01

    def run(skin):
        scene = Scene.from_mapping({**m, "integrator": {"dt": 2e-5, "skin": skin}})
        walls = WallSet(list(settled["wall_labels"]) + ["z_max"],
                        list(settled["wall_position"]) + [lid],
                        list(settled["wall_velocity"]) + [[0.0, 0.0, -0.5]])
        eng = Engine(scene, settled, walls)
        before = eng.n_rebuilds
        eng.run(0.04, 0.01)
        return eng, eng.n_rebuilds - before
    (thin, thin_rebuilds), (thick, thick_rebuilds) = run(0.0003), run(0.1)
    assert thin_rebuilds > 30 and thick_rebuilds == 0
    top = thin.wallset.labels.index("z_max")
    assert thin.walls.force[top, 2] > 1.0             # the lid does press on the packing
    for group, name in (("particles", "pos"), ("particles", "vel"), ("particles", "omega"),
                        ("particles", "force"), ("walls", "force"), ("walls", "xi")):
        np.testing.assert_array_equal(getattr(getattr(thin, group), name),
                                      getattr(getattr(thick, group), name), err_msg=name)


def test_a_mask_that_leaves_a_wall_contact_out_is_caught(small_settled):
    """Recording the contacts checks that the kernels found all of them: a wall mask with a
    touching wall's bit cleared (a bug the mask's rules exclude) stops with an error instead
    of a contact list one short."""
    m, settled = small_settled[0.3]
    eng = Engine(Scene.from_mapping(m), settled)
    floor = eng.wallset.labels.index("z_min")
    on_floor = np.flatnonzero(eng.particles.pos[:, 2] - eng.particles.radius < 0.0)
    assert on_floor.size and eng.walls.mask[on_floor[0]] & (1 << floor)
    eng.contacts()                                   # intact mask: fine
    eng.walls.mask[on_floor[0]] &= ~(1 << floor)
    with pytest.raises(RuntimeError, match="the wall mask left some out"):
        eng.contacts()


def test_history_rows_are_the_rows_with_a_nonzero_entry():
    """history_rows finds the rows with any nonzero entry, as numpy's any(axis=1) does:
    -0.0 counts as zero, NaN as nonzero, a single nonzero component in any column counts."""
    rng = np.random.default_rng(3)
    xi = rng.normal(size=(500, 3)) * (rng.random((500, 3)) < 0.2)
    xi[7] = [-0.0, 0.0, -0.0]
    xi[8] = [0.0, np.nan, 0.0]
    xi[9] = [0.0, 0.0, 1e-300]
    got = neighbours.history_rows(xi)
    np.testing.assert_array_equal(got, np.flatnonzero(xi.any(axis=1)))
    assert 7 not in got and 8 in got and 9 in got
    assert neighbours.history_rows(np.zeros((0, 3))).shape == (0,)


def test_history_pairs_placed_into_another_list_keep_each_pairs_history():
    """history_pairs names each pair with a history by its particles; place_history puts it
    into the rows of a different list (another skin, so other rows), turns round a pair
    given as (j, i) with its sign, and counts the pairs that list lacks."""
    rng = np.random.default_rng(5)
    pos = rng.uniform(0.0, 0.3, (200, 3))
    radius = rng.uniform(0.01, 0.02, 200)
    start, nbr = neighbours.build(pos, radius, 0.002)
    xi = rng.normal(size=(len(nbr), 3)) * (rng.random((len(nbr), 1)) < 0.5)
    first, second, kept = neighbours.history_pairs(start, nbr, xi)
    rows = np.flatnonzero(xi.any(axis=1))
    expect = [p for k, p in enumerate(list_pairs(start, nbr)) if k in set(rows)]
    assert list(zip(first.tolist(), second.tolist())) == expect
    np.testing.assert_array_equal(kept, xi[rows])

    start2, nbr2 = neighbours.build(pos, radius, 0.02)        # a longer list, other rows
    out = np.zeros((len(nbr2), 3))
    flip = np.arange(len(first)) % 2 == 1
    a, b = np.where(flip, second, first), np.where(flip, first, second)
    sign = np.where(flip, -1.0, 1.0)[:, None]
    assert neighbours.place_history(start2, nbr2, a, b, kept * sign, out) == 0
    by_pair = dict(zip(list_pairs(start2, nbr2), out))
    for (i, j), x in zip(expect, kept):
        np.testing.assert_array_equal(by_pair[(i, j)], x)
    assert np.count_nonzero(out.any(axis=1)) == len(expect)   # nothing else written

    short_start, short_nbr = neighbours.build(pos, radius, 0.0)  # lacks some of the pairs
    lacking = sum((i, j) not in set(list_pairs(short_start, short_nbr)) for i, j in expect)
    assert lacking > 0
    assert neighbours.place_history(short_start, short_nbr, first, second, kept,
                                    np.zeros((len(short_nbr), 3))) == lacking


def test_rewind_recovers_the_history_of_the_last_good_sample_without_its_list():
    """The engine's last good sample keeps its tangential history by pair, not by list row:
    after a rebuild with another skin and a wiped history, rewinding gives back that sample's
    contacts, forces and tangential displacements exactly."""
    from scenes import packing
    scene, particles = packing(friction=0.3)
    eng = Engine(scene, particles)
    eng.run(0.03, 0.01)
    good = eng.full_state()
    assert np.count_nonzero(good["tangential_displacement"].any(axis=1)) > 20
    eng.stepping = eng.stepping._replace(skin_min=3.0 * eng.stepping.skin_min,
                                         skin_max=3.0 * eng.stepping.skin_max)
    eng._rebuild()
    eng.neighbours.xi[:] = 0.0
    eng.walls.xi[:] = 0.0
    eng.particles.pos[:] += 1e-4
    back = eng._rewind_to_last_good()
    for key in ("position", "contact_first", "contact_second", "contact_force",
                "contact_point", "tangential_displacement", "wall_force"):
        np.testing.assert_array_equal(back[key], good[key], err_msg=key)


def test_last_good_sample_is_the_state_and_history_at_each_sample_in_kept_arrays():
    """At every sample the last good copy is the engine's state and pair history (by pair)
    of that moment; it is refilled into the same arrays from sample to sample, and when
    the contacts outgrow them (here forced by cutting them to one row) larger ones are made
    and filled in full."""
    from scenes import packing
    scene, particles = packing(friction=0.3)
    eng = Engine(scene, particles)
    refilled = 0
    for sample in range(5):
        if sample == 3:
            eng._good_pairs = tuple(a[:1] for a in eng._good_pairs)
        before = eng._good_pairs[0]
        eng.run(0.005, 0.005)
        step, first, second, xi, walls, xi_walls = eng._good_history
        assert step == eng.step
        expect = neighbours.history_pairs(eng.neighbours.start, eng.neighbours.j, eng.neighbours.xi)
        assert len(expect[0]) > 20
        for got, want in zip((first, second, xi), expect):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(walls, np.flatnonzero(eng.walls.xi.reshape(-1, 3).any(1)))
        np.testing.assert_array_equal(xi_walls, eng.walls.xi.reshape(-1, 3)[walls])
        for key, now in (("position", eng.particles.pos), ("velocity", eng.particles.vel),
                         ("angular_velocity", eng.particles.omega)):
            np.testing.assert_array_equal(eng.last_good[key], now)
            assert not np.shares_memory(eng.last_good[key], now)
        if sample == 3:
            assert eng._good_pairs[0] is not before and len(eng._good_pairs[0]) >= len(first)
        elif eng._good_pairs[0] is before:
            refilled += 1
    assert refilled >= 3


def test_adaptive_skin_between_its_bounds():
    """The skin of a new list: the narrowest at rest, wide enough for SKIN_STEPS steps of
    the fastest particle over half of it, never wider than the widest; a NaN speed gives
    the narrowest (the guard reports the NaN)."""
    dt, lo, hi = 1e-3, 0.01, 0.03
    vel = np.zeros((5, 3))
    assert neighbours.adaptive_skin(vel, dt, lo, hi) == lo
    vel[3] = [0.0, 1.2, -1.6]                                   # 2 m/s
    assert neighbours.adaptive_skin(vel, dt, lo, hi) == pytest.approx(
        2 * neighbours.SKIN_STEPS * dt * 2.0)
    vel[1] = [0.0, 0.0, -50.0]
    assert neighbours.adaptive_skin(vel, dt, lo, hi) == hi
    vel[2] = [np.nan, 0.0, 0.0]
    assert neighbours.adaptive_skin(vel[2:3], dt, lo, hi) == lo


def test_adaptive_skin_widens_while_falling_and_changes_no_result():
    """Particles falling from up to 1.2 m: the list's skin widens with their speed (fewer
    rebuilds), and the run is bit for bit that of a fixed skin (the forces come from the
    contacts, which every valid list holds)."""
    from scenes import tiny
    m = tiny()
    m["particles"]["count"] = 48                     # 12 layers of the 0.1 m grid
    scene = Scene.from_mapping(m)
    p = generate.particles(scene)
    wide, fixed = Engine(scene, p), Engine(scene, p)
    fixed.stepping = fixed.stepping._replace(skin_max=fixed.stepping.skin_min)
    skins = []
    wide.run(1.0, 0.02, lambda e: skins.append(e.neighbours.skin))
    fixed.run(1.0, 0.02)
    for group, name in (("particles", "pos"), ("particles", "vel"), ("particles", "omega"),
                        ("particles", "force"), ("particles", "torque"), ("walls", "force")):
        np.testing.assert_array_equal(getattr(getattr(wide, group), name),
                                      getattr(getattr(fixed, group), name), err_msg=name)
    np.testing.assert_array_equal(wide.contacts()["tangential_displacement"],
                                  fixed.contacts()["tangential_displacement"])
    assert max(skins) > 1.25 * wide.stepping.skin_min
    assert fixed.neighbours.skin == fixed.stepping.skin_min
    assert wide.n_rebuilds < fixed.n_rebuilds
