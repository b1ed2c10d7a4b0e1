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


# ------------------------------------------------- the general law against its definition

def _tangent_law(kt0, gamma_t, mu, r_ij, m_ij, h, fn, n, vt, xi, dt):
    """docs/physics.md's tangential law, plainly: xi turned into the tangent plane with its
    length kept (square root and all), advanced by ``vt dt``, the spring-dashpot capped at
    ``mu |fn|`` and the spring held at the cap while sliding. Returns ``(F_t, xi)``."""
    p = xi - (xi @ n) * n
    if np.linalg.norm(p) > 0.0:
        p = p * (np.linalg.norm(xi) / np.linalg.norm(p))
    p = p + vt * dt
    kt = kt0 * np.sqrt(r_ij * h)
    ft = -kt * p - gamma_t * m_ij * vt
    cap = mu * abs(fn)
    if np.linalg.norm(ft) > cap:
        ft = ft * (cap / np.linalg.norm(ft))
        if kt * np.linalg.norm(p) > cap:
            p = p * (cap / (kt * np.linalg.norm(p)))
    return ft, p


def _reference_pass(p, nl, w, law, dt):
    """Forces, torques, wall forces and new histories of every pair of the list and every
    wall, from the definitions (docs/physics.md, "Contact law"; Hooke): the relative
    velocity of the contact points ``(v_i + w_i x d_ci) - (v_j + w_j x d_cj)``, torques
    ``d_c x F``, walls as bodies of radius and mass infinite at their plane."""
    n = len(p.pos)
    force, torque = np.zeros((n, 3)), np.zeros((n, 3))
    wall_force, xi, xw = np.zeros((len(w.offset), 3)), nl.xi.copy(), w.xi.copy()
    for i in range(n):
        for k in range(nl.start[i], nl.start[i + 1]):
            j = nl.j[k]
            d = p.pos[i] - p.pos[j]
            h = p.radius[i] + p.radius[j] - np.linalg.norm(d)
            if h <= 0.0:
                xi[k] = 0.0
                continue
            nv = d / np.linalg.norm(d)
            r_ij = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j])
            m_ij = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j])
            dci, dcj = -(p.radius[i] - h / 2) * nv, (p.radius[j] - h / 2) * nv
            v = (p.vel[i] + np.cross(p.omega[i], dci)) - (p.vel[j] + np.cross(p.omega[j], dcj))
            fn = law.kn * r_ij * h - law.gamma_n * m_ij * (v @ nv)
            ft, xi[k] = _tangent_law(law.kt, law.gamma_t, law.mu, r_ij, m_ij, h, fn, nv,
                                     v - (v @ nv) * nv, nl.xi[k], dt)
            f = fn * nv + ft
            force[i] += f
            force[j] -= f
            torque[i] += np.cross(dci, f)
            torque[j] -= np.cross(dcj, f)
        for k in range(len(w.offset)):
            dist = w.normal[k] @ p.pos[i] - w.offset[k]
            h = p.radius[i] - dist
            if h <= 0.0:
                xw[i, k] = 0.0
                continue
            nv, dc = w.normal[k], -dist * w.normal[k]
            kn, kt, gn, gt, mu = w.law[k, [state.WALL_KN, state.WALL_KT, state.WALL_GAMMA_N,
                                           state.WALL_GAMMA_T, state.WALL_MU]]
            v = p.vel[i] + np.cross(p.omega[i], dc) - w.vel[k]
            r, m = p.radius[i], p.mass[i]
            fn = kn * r * h - gn * m * (v @ nv)
            ft, xw[i, k] = _tangent_law(kt, gt, mu, r, m, h, fn, nv, v - (v @ nv) * nv,
                                        w.xi[i, k], dt)
            f = fn * nv + ft
            force[i] += f
            wall_force[k] -= f
            torque[i] += np.cross(dc, f)
    return force, torque, wall_force, xi, xw


def test_frictional_kernel_is_the_law_as_defined():
    """The packing of 216 spheres with random velocities and spins, and histories half nearly
    in their pair's tangent plane (the series branch of the rotation) and half anywhere (the
    square root's): the general kernel's forces, torques, wall forces and new histories are
    those of the law written plainly from its definition, to rounding. A sign or lever
    wrong in the contact velocities or torques, or a rotation that changes the history's
    length, is far outside that."""
    scene, p0 = packing(friction=0.3)
    eng = Engine(scene, p0)
    p, nl, w, law = _fresh(eng.particles), eng.neighbours, eng.walls, eng.law
    rng = np.random.default_rng(11)
    xi = rng.normal(0.0, 1e-5, (len(nl.j), 3))
    rows = np.repeat(np.arange(eng.n), np.diff(nl.start))
    sep = p.pos[rows] - p.pos[nl.j]
    nv = sep / np.linalg.norm(sep, axis=1)[:, None]
    tangent = xi - np.sum(xi * nv, axis=1)[:, None] * nv
    near = rng.random(len(xi)) < 0.5
    xi[near] = tangent[near] + 1e-11 * nv[near]          # t = (xi.n)^2/|xi|^2 near 1e-13
    nl = nl._replace(xi=xi)
    near_wall = (w.mask[:, None] >> np.arange(len(w.offset))) & 1    # (far ones hold zeros)
    w = w._replace(xi=rng.normal(0.0, 1e-5, w.xi.shape) * near_wall[:, :, None])
    want = _reference_pass(p, nl, w, law, eng.dt)
    m = contact.count_contacts(p, nl, w)
    assert m > eng.n and law.mu > 0 and law.gamma_t > 0 and not law.hertz   # (Hooke above)
    wall_force = np.zeros((len(w.offset), 3))
    _rows(True, p, nl, w, law, eng.dt, wall_force, state.records(0))
    for got, ref in zip((p.force, p.torque, wall_force, nl.xi, w.xi), want):
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-11 * np.abs(ref).max())
    assert np.abs(p.torque).max() > 1e-3 * p.radius.max() * np.abs(p.force).max()  # friction


def test_history_turned_into_the_tangent_plane_keeps_its_length_to_rounding():
    """The rotation of the tangential history (no slip, no motion, no dashpot): for normals
    turned from nearly nothing (the series branch, up to ``SERIES_MAX``) to far (the square
    root's), the result is in the tangent plane and as long as before, to a few units in the
    last place (lengths taken in extended precision). A series coefficient off by a few per
    cent, or the series used where it is not below rounding, shows there."""
    rng = np.random.default_rng(5)
    worst_len = worst_perp = 0.0
    for t in np.geomspace(1e-16, 1e-1, 400):
        nv = rng.normal(size=3)
        nv /= np.linalg.norm(nv)
        tang = np.cross(nv, rng.normal(size=3))
        tang *= 1e-5 / np.linalg.norm(tang)
        xi = tang + np.sqrt(t / (1.0 - t)) * 1e-5 * nv      # (xi.n)^2/|xi|^2 = t
        out = contact._tangential(1e9, 0.0, 1e6, 0.01, 1.0, 1e-4, 1.0, nv[0], nv[1], nv[2],
                                  0.0, 0.0, 0.0, xi[0], xi[1], xi[2], 0.0)
        got = np.array(out[3:], dtype=np.longdouble)
        length = np.sqrt(np.sum(xi.astype(np.longdouble) ** 2))
        worst_len = max(worst_len, float(abs(np.sqrt(np.sum(got ** 2)) / length - 1)))
        worst_perp = max(worst_perp, float(abs(got @ nv.astype(np.longdouble)) / length))
    eps = np.finfo(float).eps
    assert worst_len < 4 * eps and worst_perp < 4 * eps
