"""The contact kernels: the frictionless kernel is the general law at mu = 0, bit for bit, and
prefetching (large N) changes no result."""

import numpy as np

from granular.engine import contact, state
from granular.engine.engine import Engine
from granular.engine.prefetch import MIN_PARTICLES
from scenes import packing


def _rows(frictional, p, nl, w, law, hist_dt, wall_force, rec):
    """One kernel's pass over every row, on zeroed forces (no far reactions)."""
    far_j, far_f = np.zeros(0, dtype=np.int64), np.zeros((0, 6))
    n = p.pos.shape[0]
    if frictional:
        return contact.frictional_rows(0, n, p, nl, w, law, hist_dt, True, wall_force, rec,
                                       far_j, far_f)
    return contact.frictionless_rows(0, n, p, nl, w, law, wall_force, rec, far_j, far_f)


def _fresh(p):
    """``p`` with new zero forces and torques (the kernels add to them)."""
    return p._replace(force=np.zeros_like(p.pos), torque=np.zeros_like(p.pos))


def test_frictionless_kernel_is_the_general_law_at_mu_0():
    """A dense packing in a closed box with random velocities: the general kernel at mu = 0,
    without spin or history, gives the frictionless kernel's forces, wall forces, largest
    overlap and contact records to the last bit (both are compiled with FMA contraction, so
    the same expressions must fuse alike), and no torque or history."""
    scene, p = packing(friction=0.0)
    eng = Engine(scene, p)
    n, nw = eng.n, len(eng.walls.offset)
    m = contact.count_contacts(eng.particles, eng.neighbours, eng.walls)
    assert m > n                                        # a packing full of contacts

    p0 = _fresh(eng.particles)
    w0, rec0 = np.zeros((nw, 3)), state.records(m)
    n0, worst0, q0, _ = _rows(False, p0, eng.neighbours, eng.walls, eng.law, eng.dt, w0, rec0)

    p1 = _fresh(eng.particles)._replace(omega=np.zeros((n, 3)))
    nl1 = eng.neighbours._replace(xi=np.zeros((len(eng.neighbours.j), 3)))
    walls1 = eng.walls._replace(xi=np.zeros((n, nw, 3)))
    law1 = eng.law._replace(frictional=True, mu=0.0)
    w1, rec1 = np.zeros((nw, 3)), state.records(m)
    n1, worst1, q1, _ = _rows(True, p1, nl1, walls1, law1, eng.dt, w1, rec1)

    assert (n0, worst0, q0) == (n1, worst1, q1) and n0 == m
    np.testing.assert_array_equal(p1.force, p0.force)
    np.testing.assert_array_equal(w1, w0)
    for a, b in zip(rec0, rec1):
        np.testing.assert_array_equal(b, a)
    assert not p1.torque.any() and not nl1.xi.any() and not walls1.xi.any()


def _padded(a, extra, fill):
    """``a`` with ``extra`` rows of ``fill`` appended (same dtype)."""
    pad = np.full((extra,) + a.shape[1:], fill, dtype=a.dtype)
    return np.concatenate([a, pad])


def test_prefetching_changes_no_result():
    """The kernels prefetch their partners' state only for N >= MIN_PARTICLES. The packing
    of 216 spheres (history, spins and velocities random, frictional law) padded with enough
    isolated particles to switch prefetching on (appended, in no row, touching nothing) gives
    its particles the forces, torques, updated histories, wall forces and records it gives
    alone, to the last bit; and the same for the frictionless kernel."""
    scene, p = packing(friction=0.3)
    eng = Engine(scene, p)
    n, nw = eng.n, len(eng.walls.offset)
    extra = MIN_PARTICLES
    rng = np.random.default_rng(7)
    xi0 = rng.normal(0.0, 1e-5, (len(eng.neighbours.j), 3))
    xw0 = rng.normal(0.0, 1e-5, (n, nw, 3))
    centre = 0.5 * (np.asarray(scene.box.lower) + np.asarray(scene.box.upper))
    m = contact.count_contacts(eng.particles, eng.neighbours, eng.walls)
    assert m > n

    def inputs(pad):
        """The groups, alone or with the isolated particles appended (history copied: it is
        advanced in place)."""
        part, nl, w = eng.particles, eng.neighbours, eng.walls
        start, mask, xw = nl.start, w.mask, xw0.copy()
        if pad:
            fills = dict(radius=1e-6, mass=1.0)
            part = part._replace(**{f: _padded(getattr(part, f), extra, fills.get(f, 0.0))
                                    for f in part._fields})
            part.pos[n:] = centre              # inside every wall, in no row of the list
            start = _padded(start, extra, start[-1])          # empty rows
            mask = _padded(mask, extra, 0)
            xw = _padded(xw, extra, 0.0)
        return (_fresh(part), nl._replace(start=start, xi=xi0.copy()),
                w._replace(mask=mask, xi=xw))

    def run(frictional, pad):
        part, nl, w = inputs(pad)
        wall_force, rec = np.zeros((nw, 3)), state.records(m)
        out = _rows(frictional, part, nl, w, eng.law, eng.dt, wall_force, rec)
        return (out, part.force[:n], part.torque[:n], wall_force, nl.xi, w.xi[:n], tuple(rec))

    for frictional in (True, False):
        alone, padded = run(frictional, False), run(frictional, True)
        assert alone[0] == padded[0] and alone[0][0] == m     # records, worst overlap, particle
        for a, b in zip(alone[1:], padded[1:]):
            for x, y in zip(a, b) if isinstance(a, tuple) else ((a, b),):
                np.testing.assert_array_equal(y, x)
    assert padded[1].any()
