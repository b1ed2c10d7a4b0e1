"""The parallel kernels: the serial results up to the order of summation, deterministic, and
the thread setting (granular.engine.parallel) honoured."""

import numba
import numpy as np
import pytest

from granular.engine import contact, neighbours, parallel, state
from granular.engine.engine import Engine
from granular.pipeline import simulation

from scenes import packing


@pytest.fixture(autouse=True)
def serial_again(monkeypatch):
    """Every test starts and ends with the default: no request, no environment variable."""
    monkeypatch.delenv("GRANULAR_THREADS", raising=False)
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    parallel.set_threads(None)
    parallel.set_cores(None)
    yield
    monkeypatch.delenv("GRANULAR_THREADS", raising=False)
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    parallel.set_threads(None)
    parallel.set_cores(None)


def relative(a, b):
    """Largest difference over the largest magnitude."""
    scale = np.abs(a).max()
    return np.abs(a - b).max() / scale if scale > 0 else np.abs(b).max()


def arrays(a, b, *names):
    """``(name, a's array, b's array)`` of two engines: ``name`` a field of the particles'
    group or ``group.field``."""
    def get(eng, name):
        group, _, field = name.rpartition(".")
        return getattr(getattr(eng, group or "particles"), field)
    return [(name, get(a, name), get(b, name)) for name in names]


def run(scene, particles, threads, steps=200):
    parallel.set_threads(threads)
    eng = Engine(scene, particles)
    eng.run(steps * eng.dt, 50 * eng.dt)
    return eng


# ------------------------------------------------------------------------- forces


@pytest.mark.parametrize("n_blocks", [2, 3, 7])
@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_block_forces_equal_the_serial_ones(n_blocks, friction):
    """One force evaluation in fixed row blocks: the forces, torques and wall forces are the
    serial ones to rounding, the contact history and the largest overlap exactly."""
    scene, p = packing(friction)
    eng = Engine(scene, p)
    frictional = eng.frictional
    n, nw = eng.n, len(eng.walls.offset)
    serial = eng.particles._replace(force=np.zeros((n, 3)), torque=np.zeros((n, 3)))
    nl1 = eng.neighbours._replace(xi=eng.neighbours.xi.copy())
    w1 = eng.walls._replace(xi=eng.walls.xi.copy(), force=np.zeros((nw, 3)))
    _, worst1, p1 = contact.forces(serial, nl1, w1, eng.law, eng.dt, True, state.records(0))
    assert worst1 > 0.05 and (np.abs(serial.force) > 0).sum() > n   # a packing full of contacts

    blocks = neighbours.make_blocks(eng.neighbours, nw, n_blocks)
    assert blocks.far_j.shape[1] > 0                      # blocks do share pairs
    # stale values must not leak in: every output and scratch array starts as NaN
    blocks = blocks._replace(wall=np.full_like(blocks.wall, np.nan),
                             far_f=np.full_like(blocks.far_f, np.nan))
    par = eng.particles._replace(force=np.full((n, 3), np.nan),
                                 torque=np.zeros((n, 3)) if not frictional
                                 else np.full((n, 3), np.nan))  # left alone when frictionless
    nl2 = eng.neighbours._replace(xi=eng.neighbours.xi.copy())
    w2 = eng.walls._replace(xi=eng.walls.xi.copy(), force=np.full((nw, 3), np.nan))
    worst2, p2 = contact.forces_blocks(par, nl2, w2, eng.law, eng.dt, True, blocks)
    assert blocks.n_far.max() <= blocks.far_j.shape[1] and blocks.n_far[-1] == 0
    if frictional:
        assert relative(serial.torque, par.torque) < 1e-12
        np.testing.assert_array_equal(nl2.xi, nl1.xi)
        np.testing.assert_array_equal(w2.xi, w1.xi)
    assert relative(serial.force, par.force) < 1e-12
    assert relative(w1.force, w2.force) < 1e-12
    assert (worst2, p2) == (worst1, p1)


def test_row_blocks_cover_the_list_in_balanced_pieces():
    scene, p = packing()
    eng = Engine(scene, p)
    nw = len(eng.walls.offset)
    cost = np.diff(eng.neighbours.start) + nw + 1
    for nb in (1, 2, 3, 8):
        b = parallel.row_blocks(eng.neighbours.start, nw, nb)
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
        for name, a, b in arrays(serial, par, "pos", "vel", "omega", "force", "torque",
                                 "walls.force"):
            assert relative(a, b) < 1e-12, name
        assert par.ke == pytest.approx(serial.ke, rel=1e-12)
        assert par.n_rebuilds == serial.n_rebuilds
        assert par.max_overlap_seen == serial.max_overlap_seen


def test_parallel_runs_are_deterministic():
    """The blocks are fixed by the list and the thread count, the sums taken in block order:
    two runs on 2 threads give the same bits."""
    scene, p = packing()
    a, b = run(scene, p, 2), run(scene, p, 2)
    for name, x, y in arrays(a, b, "pos", "vel", "omega", "force", "torque", "neighbours.xi",
                             "walls.xi"):
        np.testing.assert_array_equal(x, y, err_msg=name)
    assert a.ke == b.ke


def test_blocks_beyond_the_cores_queue_with_the_same_bits():
    """Three blocks on one core (set_cores) run one after another: the same bits as on three
    threads, so a job's dataset does not depend on the cores it was given."""
    scene, p = packing(0.3)
    free = run(scene, p, 3)
    parallel.set_cores(1)
    queued = run(scene, p, 3)
    assert queued.threads == 3 and numba.get_num_threads() == 1
    for name, x, y in arrays(free, queued, "pos", "vel", "omega", "force", "torque",
                             "neighbours.xi", "walls.xi", "walls.force"):
        np.testing.assert_array_equal(x, y, err_msg=name)
    with pytest.raises(ValueError, match="core count 0"):
        parallel.set_cores(0)


def test_one_thread_is_the_serial_path():
    """set_threads(1) and the default give the same bits (the serial kernels)."""
    scene, p = packing()
    a = run(scene, p, None)
    b = run(scene, p, 1)
    assert a.threads == b.threads == 1
    for name, x, y in arrays(a, b, "pos", "vel", "omega", "neighbours.xi"):
        np.testing.assert_array_equal(x, y, err_msg=name)


# ------------------------------------------------------------------ the thread setting


def test_default_is_one_thread():
    assert parallel.threads() == 1


def test_set_threads_is_honoured():
    assert simulation.set_threads(2) == 2           # the stages' call sets the kernels' count
    assert parallel.threads() == 2
    assert numba.get_num_threads() == min(2, numba.config.NUMBA_NUM_THREADS)
    scene, p = packing(n_side=3)
    eng = Engine(scene, p)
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
