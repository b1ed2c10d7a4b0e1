"""The parallel kernels: the serial results up to the order of summation, deterministic, and
the thread setting (granular.parallel) honoured."""

import numba
import numpy as np
import pytest

from granular import contact, neighbours, parallel, simulate, stages
from scenes import packing


@pytest.fixture(autouse=True)
def serial_again(monkeypatch):
    """Every test starts and ends with the default: no request, no environment variable."""
    monkeypatch.delenv("GRANULAR_THREADS", raising=False)
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    parallel.set_threads(None)
    yield
    monkeypatch.delenv("GRANULAR_THREADS", raising=False)
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    parallel.set_threads(None)


def relative(a, b):
    """Largest difference over the largest magnitude."""
    scale = np.abs(a).max()
    return np.abs(a - b).max() / scale if scale > 0 else np.abs(b).max()


def run(scene, particles, threads, steps=200):
    parallel.set_threads(threads)
    eng = simulate.Engine(scene, particles)
    eng.run(steps * eng.dt, 50 * eng.dt)
    return eng


# ------------------------------------------------------------------------- forces


@pytest.mark.parametrize("n_blocks", [2, 3, 7])
@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_block_forces_equal_the_serial_ones(n_blocks, friction):
    """One force evaluation in fixed row blocks: the forces, torques and wall forces are the
    serial ones to rounding, the contact history and the largest overlap exactly."""
    scene, p = packing(friction)
    eng = simulate.Engine(scene, p)
    frictional = eng.frictional
    c = scene.contact
    args = (eng.pos, eng.vel, eng.omega, eng.radius, eng.mass, eng.nl_start, eng.nl_j)
    walls = (eng.w_normal, eng.w_offset, eng.w_vel, eng.w_mask)
    law = (eng.kn_coef, eng.kt_coef, eng.hertz, c.damping_normal, c.damping_tangential,
           c.friction, eng.dt)
    n, nw = eng.n, len(eng.w_offset)
    no_i, no_v = np.zeros(0, dtype=np.int64), np.zeros((0, 3))

    f1, t1, w1 = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((nw, 3))
    xi1, xw1 = eng.xi_pair.copy(), eng.xi_wall.copy()
    if frictional:
        _, worst1, p1 = contact.forces_frictional(*args, xi1, *walls, xw1, *law, f1, t1, w1,
                                                  True, no_i, no_i, no_v, no_v, no_v)
    else:
        _, worst1, p1 = contact.forces_frictionless(eng.pos, eng.vel, eng.radius, eng.mass,
                                                    eng.nl_start, eng.nl_j, *walls[:3], eng.kn_coef,
                                                    eng.hertz, c.damping_normal, f1, w1,
                                                    no_i, no_i, no_v, no_v)
    assert worst1 > 0.05 and (np.abs(f1) > 0).sum() > n    # a packing full of contacts

    rows = parallel.row_blocks(eng.nl_start, nw, n_blocks)
    far = contact.far_capacity(eng.nl_start, eng.nl_j, rows)
    assert far > 0                                        # blocks do share pairs
    f2, t2, w2 = np.full((n, 3), np.nan), np.full((n, 3), np.nan), np.full((nw, 3), np.nan)
    if not frictional:
        t2[:] = 0.0                                       # left alone when frictionless
    acc_w = np.full((n_blocks, nw, 3), np.nan)           # stale values must not leak in
    far_j = np.zeros((n_blocks, far), dtype=np.int64)
    far_f = np.full((n_blocks, far, 6), np.nan)
    n_far = np.zeros(n_blocks, dtype=np.int64)
    worst_b, worst_pb = np.zeros(n_blocks), np.zeros(n_blocks, dtype=np.int64)
    xi2, xw2 = eng.xi_pair.copy(), eng.xi_wall.copy()
    worst2, p2 = contact.forces_blocks(frictional, rows, *args, xi2, *walls, xw2, *law, True,
                                       f2, t2, w2, acc_w, far_j, far_f, n_far, worst_b,
                                       worst_pb)
    assert n_far.max() <= far and n_far[-1] == 0
    if frictional:
        assert relative(t1, t2) < 1e-12
        np.testing.assert_array_equal(xi2, xi1)
        np.testing.assert_array_equal(xw2, xw1)
    assert relative(f1, f2) < 1e-12
    assert relative(w1, w2) < 1e-12
    assert (worst2, p2) == (worst1, p1)


def test_row_blocks_cover_the_list_in_balanced_pieces():
    scene, p = packing()
    eng = simulate.Engine(scene, p)
    nw = len(eng.w_offset)
    cost = np.diff(eng.nl_start) + nw + 1
    for nb in (1, 2, 3, 8):
        b = parallel.row_blocks(eng.nl_start, nw, nb)
        assert b[0] == 0 and b[-1] == eng.n and np.all(np.diff(b) >= 0) and len(b) == nb + 1
        per = np.add.reduceat(cost, b[:-1]) if nb > 1 else [cost.sum()]
        assert max(per) <= cost.sum() / nb + cost.max()
    np.testing.assert_array_equal(parallel.even_blocks(10, 3), [0, 3, 6, 10])


# ------------------------------------------------------------------- trajectories


@pytest.mark.parametrize("scheme", ["gear5", "verlet"])
@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_parallel_trajectory_equals_the_serial_one(scheme, friction):
    """200 steps (with list rebuilds) on 2 and 3 threads: the serial trajectory to 1e-12."""
    scene, p = packing(friction, scheme)
    serial = run(scene, p, 1)
    assert serial.threads == 1 and serial.n_rebuilds >= 1
    for threads in (2, 3):
        par = run(scene, p, threads)
        assert par.threads == threads
        for name in ("pos", "vel", "omega", "force", "torque", "wall_force"):
            assert relative(getattr(serial, name), getattr(par, name)) < 1e-12, name
        assert par.ke == pytest.approx(serial.ke, rel=1e-12)
        assert par.n_rebuilds == serial.n_rebuilds
        assert par.max_overlap_seen == serial.max_overlap_seen


def test_parallel_runs_are_deterministic():
    """The blocks are fixed by the list and the thread count, the sums taken in block order:
    two runs on 2 threads give the same bits."""
    scene, p = packing()
    a, b = run(scene, p, 2), run(scene, p, 2)
    for name in ("pos", "vel", "omega", "force", "torque", "xi_pair", "xi_wall"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.ke == b.ke


def test_one_thread_is_the_serial_path():
    """set_threads(1) and the default give the same bits (the serial kernels)."""
    scene, p = packing()
    a = run(scene, p, None)
    b = run(scene, p, 1)
    assert a.threads == b.threads == 1
    for name in ("pos", "vel", "omega", "xi_pair"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


# ------------------------------------------------------------------ the thread setting


def test_default_is_one_thread():
    assert parallel.threads() == 1


def test_set_threads_is_honoured():
    assert stages.set_threads is parallel.set_threads
    assert stages.set_threads(2) == 2
    assert parallel.threads() == 2
    assert numba.get_num_threads() == min(2, numba.config.NUMBA_NUM_THREADS)
    scene, p = packing(n_side=3)
    eng = simulate.Engine(scene, p)
    eng.run(5 * eng.dt, eng.dt)
    assert eng.threads == 2
    parallel.set_threads(1)
    eng.run(5 * eng.dt, eng.dt)
    assert eng.threads == 1


def test_environment_sets_the_threads(monkeypatch):
    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")
    assert parallel.threads() == 2
    monkeypatch.setenv("GRANULAR_THREADS", "3")          # GRANULAR_THREADS comes first
    assert parallel.threads() == 3
    assert parallel.set_threads(1) == 1                   # and a call before both
    parallel.set_threads(None)
    assert parallel.threads() == 3


@pytest.mark.parametrize("bad", [0, -2])
def test_bad_thread_counts_are_refused(bad, monkeypatch):
    with pytest.raises(ValueError, match="thread count"):
        parallel.set_threads(bad)
    monkeypatch.setenv("GRANULAR_THREADS", "two")
    with pytest.raises(ValueError, match="GRANULAR_THREADS"):
        parallel.threads()


def test_needs_rebuild_shortcut_matches_the_exact_test():
    """The square-root-free shortcut of past_half_skin never changes the decision."""
    rng = np.random.default_rng(1)
    half, dt = 0.005, 1e-4
    for scale in (1e-4, 1e-3, 2.4e-3, 2.6e-3, 5e-3):
        d = rng.normal(0.0, scale, (2000, 3))
        v = rng.normal(0.0, scale / dt / 4, (2000, 3))
        for (dx, dy, dz), (vx, vy, vz) in zip(d, v):
            lim = half - 2.0 * dt * np.sqrt(vx ** 2 + vy ** 2 + vz ** 2)
            exact = lim <= 0.0 or dx * dx + dy * dy + dz * dz > lim * lim
            assert neighbours.past_half_skin(dx, dy, dz, vx, vy, vz, dt, half) == exact
