"""The contact kernels: the frictionless kernel is the general law at mu = 0, bit for bit, and
prefetching (large N) changes no result."""

import numpy as np

from granular import contact, simulate
from scenes import packing


def test_frictionless_kernel_is_the_general_law_at_mu_0():
    """A dense packing in a closed box with random velocities: the general kernel at mu = 0,
    without spin or history, gives the frictionless kernel's forces, wall forces, largest
    overlap and contact records to the last bit (both are compiled with FMA contraction, so
    the same expressions must fuse alike), and no torque or history."""
    scene, p = packing(friction=0.0)
    eng = simulate.Engine(scene, p)
    c = scene.contact
    n, nw = eng.n, len(eng.w_offset)
    m = contact.count_contacts(eng.pos, eng.radius, eng.nl_start, eng.nl_j, eng.w_normal,
                               eng.w_offset)
    assert m > n                                        # a packing full of contacts

    def records(third):
        return (np.zeros(m, dtype=np.int64), np.zeros(m, dtype=np.int64), np.zeros((m, 3)),
                np.zeros((m, 3))) + ((np.zeros((m, 3)),) if third else ())

    walls = (eng.w_normal, eng.w_offset, eng.w_vel, eng.w_mask)
    f0, w0 = np.zeros((n, 3)), np.zeros((nw, 3))
    rec0 = records(False)
    n0, worst0, p0 = contact.forces_frictionless(
        eng.pos, eng.vel, eng.radius, eng.mass, eng.nl_start, eng.nl_j, *walls[:3], eng.kn_coef,
        eng.hertz, c.damping_normal, f0, w0, *rec0)

    f1, t1, w1 = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((nw, 3))
    xi, xw = np.zeros((len(eng.nl_j), 3)), np.zeros((n, nw, 3))
    rec1 = records(True)
    n1, worst1, p1 = contact.forces_frictional(
        eng.pos, eng.vel, np.zeros((n, 3)), eng.radius, eng.mass, eng.nl_start, eng.nl_j, xi,
        *walls, xw, eng.kn_coef, eng.kt_coef, eng.hertz, c.damping_normal,
        c.damping_tangential, 0.0, eng.dt, f1, t1, w1, True, *rec1)

    assert (n0, worst0, p0) == (n1, worst1, p1) and n0 == m
    np.testing.assert_array_equal(f1, f0)
    np.testing.assert_array_equal(w1, w0)
    for a, b in zip(rec0, rec1):
        np.testing.assert_array_equal(b, a)
    assert not t1.any() and not xi.any() and not xw.any()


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
    from granular.prefetch import MIN_PARTICLES
    scene, p = packing(friction=0.3)
    eng = simulate.Engine(scene, p)
    c = scene.contact
    n, nw = eng.n, len(eng.w_offset)
    extra = MIN_PARTICLES
    rng = np.random.default_rng(7)
    xi0 = rng.normal(0.0, 1e-5, (len(eng.nl_j), 3))
    xw0 = rng.normal(0.0, 1e-5, (n, nw, 3))
    centre = 0.5 * (np.asarray(scene.box.lower) + np.asarray(scene.box.upper))
    m = contact.count_contacts(eng.pos, eng.radius, eng.nl_start, eng.nl_j, eng.w_normal,
                               eng.w_offset)
    assert m > n

    def inputs(pad):
        """The per-particle inputs (and the wall history, advanced in place: a copy), alone
        or with the isolated particles appended."""
        arrays = dict(pos=eng.pos, vel=eng.vel, omega=eng.omega, radius=eng.radius,
                      mass=eng.mass, start=eng.nl_start, w_mask=eng.w_mask, xw=xw0)
        if pad:
            fills = dict(radius=1e-6, mass=1.0, start=eng.nl_start[-1])  # empty rows
            arrays = {k: _padded(a, extra, fills.get(k, 0)) for k, a in arrays.items()}
            arrays["pos"][n:] = centre          # inside every wall, in no row of the list
        arrays["xw"] = arrays["xw"].copy()
        return arrays

    def frictional(pad):
        a = inputs(pad)
        k = len(a["pos"])
        f, t, w = np.zeros((k, 3)), np.zeros((k, 3)), np.zeros((nw, 3))
        xi = xi0.copy()                          # advanced in place
        rec = (np.zeros(m, dtype=np.int64), np.zeros(m, dtype=np.int64), np.zeros((m, 3)),
               np.zeros((m, 3)), np.zeros((m, 3)))
        out = contact.forces_frictional(
            a["pos"], a["vel"], a["omega"], a["radius"], a["mass"], a["start"], eng.nl_j, xi,
            eng.w_normal, eng.w_offset, eng.w_vel, a["w_mask"], a["xw"], eng.kn_coef,
            eng.kt_coef, eng.hertz, c.damping_normal, c.damping_tangential, c.friction,
            eng.dt, f, t, w, True, *rec)
        return out, f[:n], t[:n], w, xi, a["xw"][:n], rec

    def frictionless(pad):
        a = inputs(pad)
        k = len(a["pos"])
        f, w = np.zeros((k, 3)), np.zeros((nw, 3))
        rec = (np.zeros(m, dtype=np.int64), np.zeros(m, dtype=np.int64), np.zeros((m, 3)),
               np.zeros((m, 3)))
        out = contact.forces_frictionless(
            a["pos"], a["vel"], a["radius"], a["mass"], a["start"], eng.nl_j, eng.w_normal,
            eng.w_offset, eng.w_vel, eng.kn_coef, eng.hertz, c.damping_normal, f, w, *rec)
        return out, f[:n], w, rec

    for kernel in (frictional, frictionless):
        alone, padded = kernel(False), kernel(True)
        assert alone[0] == padded[0] and alone[0][0] == m     # records, worst overlap, particle
        for a, b in zip(alone[1:], padded[1:]):
            for x, y in zip(a, b) if isinstance(a, tuple) else ((a, b),):
                np.testing.assert_array_equal(y, x)
    assert padded[1].any()
