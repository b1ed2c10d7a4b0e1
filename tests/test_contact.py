"""The contact kernels: the frictionless kernel is the general law at mu = 0, bit for bit."""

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
