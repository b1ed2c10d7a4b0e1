"""Contact forces of the paper's visco-elastic model (Eq. 5) and their torques (Eq. 4).

Units: SI throughout (m, kg, s, N, N m). Sign conventions, used everywhere in the package:

- For a pair (i, j) with i < j the unit normal ``n = (x_i - x_j)/|x_i - x_j|`` points from j
  to i; the overlap ``h = R_i + R_j - |x_i - x_j|`` is positive in contact.
- ``F`` is the force on i from j; j receives ``-F``. Torque on i is ``d_ci x F`` (Eq. 4),
  with the lever ``d_ci = C - x_i`` from the centre to the contact point C.
- The contact point of a pair is the middle of the overlap, ``C = x_i - (R_i - h/2) n``.
  Against a rigid plane wall the whole overlap belongs to the particle, so C is the foot of
  the perpendicular on the wall plane, ``C = x_i - (R_i - h) n``, with n the wall's inward
  normal (from the wall to the particle), so that the whole-box average of Eq. 1 meets the
  wall reactions on the wall planes (docs/physics.md, "Wall contact point").
- Walls are planes ``n_w . x = d_w`` with inward unit normal ``n_w``; a wall is the ``j`` side
  of its contacts with ``R_ij = R_i`` and ``m_ij = m_i``, and its own constants ``kn, kt,
  gamma_n, gamma_t, mu`` (``w.law``: its material and the particles',
  :mod:`granular.model.materials`; the particles' own by default). The wall force
  accumulates the force the particles exert on each wall (``-F`` of each wall contact).

The law (docs/physics.md, "Contact law", resolving Eq. 5):

    F_n^e  = (2/3) E/(1-nu^2) R_ij^(2-alpha) h^alpha n        alpha = 1 (Hooke) or 3/2 (Hertz)
    F_n^v  = -gamma_n m_ij v_n
    F_t^st = -(8/3) G sqrt(R_ij h)/(2-nu) xi - gamma_t m_ij v_t,    xi = int v_t dt
    |F_t|  = min(|F_t^st|, mu |F_n^e + F_n^v|)

``xi`` is kept per contact, turned into the current tangent plane each step (its length kept),
and rescaled while sliding so that the spring alone stays at the Coulomb cap. A contact ends
when ``h`` returns to zero; the normal force may pull briefly before that (the linear
spring-dashpot's classical rule, which gives ``e = exp(-gamma_n t_c/2)``).

The kernels take the state groups of :mod:`granular.engine.state`. :func:`frictional_rows` is
the general law over a range of rows of the neighbour list; :func:`frictionless_rows` is the
same law with ``mu = 0`` and no tangential history, rotation or torque, which a frictionless
scene does not need (both give the same forces, bit for bit, at ``mu = 0``; they share their
pair geometry, reactions, records and wall geometry). :func:`forces` runs one of them over
every row; :func:`forces_blocks` runs fixed blocks of rows in parallel, each writing only its
own particles and listing the reactions on the others, which are then added in block order
(:mod:`granular.engine.parallel`: deterministic for a given thread count, the serial result
up to the order of summation). From :data:`granular.engine.prefetch.MIN_PARTICLES` particles
on, each row also prefetches the state of a partner a few rows ahead
(:mod:`granular.engine.prefetch`; no value changes).

:func:`elastic_energy`, the energy stored in the law's springs, is the energy guard's
(:mod:`granular.engine.guard`) and takes the contacts as the force kernels do, with their
helpers. The rows are those of the list of :mod:`granular.engine.neighbours`; the loop that
calls the kernels every step is :func:`granular.engine.integrate.advance`.
"""

import numpy as np
from numba import njit, prange

from .cache import lock_numba_cache
from .prefetch import MIN_PARTICLES, ROWS_AHEAD, prefetch
from .state import (
    CAP_ELASTIC,
    CAP_TOTAL,
    WALL_GAMMA_N,
    WALL_GAMMA_T,
    WALL_KN,
    WALL_KT,
    WALL_MU,
    Records,
)

lock_numba_cache()   # saves to numba's cache one process at a time (granular.engine.cache)

# LLVM may fuse a multiply and an add into one FMA instruction (numba's fastmath flag
# "contract" alone: no reassociation, no approximate division or root, so every sum is still
# taken in the order written). A fused result is rounded once instead of twice, so the bits
# depend on the CPU having FMA (every x86-64 since 2013, every ARMv8): runs are reproducible
# on a machine and differ across machines by rounding (benchmarks/README.md, "FMA").
FMA = {"contract"}

SERIES_MAX = 1e-6
"""Below this ``t = (xi.n)^2/|xi|^2`` the tangential history's rescale after its projection
on the tangent plane, ``(1 - t)^(-1/2)``, is taken by its series ``1 + t/2 + 3t^2/8``: the
first term left out, ``5t^3/16 < 3.2e-19``, is far below rounding (1.1e-16). The normal of a
lasting contact turns much less than that in a step; a faster one takes the square root."""


@njit(cache=True, fastmath=FMA, inline="always")
def normal_elastic(kn, hertz, r_ij, h):
    """Magnitude of F_n^e (N) for overlap ``h`` (m): ``kn R_ij^(2-alpha) h^alpha``."""
    if hertz:
        return kn * np.sqrt(r_ij * h) * h
    return kn * r_ij * h


@njit(cache=True, fastmath=FMA, inline="always")
def _elastic_apart(kn, hertz, r_ij, h):
    """:func:`normal_elastic` with its products grouped otherwise (equal to rounding): the
    elastic normal force a variant's cap takes. The same expression would be merged with the
    normal force's, and its product, used twice, would no longer fuse into ``F_n^e - gamma_n
    m_ij v_n`` (:data:`FMA`): today's law would then change by rounding."""
    if hertz:
        return kn * (np.sqrt(r_ij * h) * h)
    return kn * (r_ij * h)


@njit(cache=True, fastmath=FMA, inline="always", error_model="numpy")
def _tangential(kt0, gamma_t, mu, r_ij, m_ij, h, fn, nx, ny, nz, vtx, vty, vtz, x0, x1, x2,
                hist_dt):
    """Tangential force and updated history of one contact of the law ``kt0`` (Pa),
    ``gamma_t`` (1/s), ``mu`` (a pair's, or a wall's).

    ``fn`` is the signed normal force along n (N); ``v_t`` (m/s) the tangential relative
    velocity; ``x0..x2`` the stored tangential displacement xi (m). Returns
    ``(ftx, fty, ftz, xi0, xi1, xi2)``.
    """
    p0, p1, p2 = _turn(x0, x1, x2, nx, ny, nz)
    p0 += vtx * hist_dt
    p1 += vty * hist_dt
    p2 += vtz * hist_dt
    kt = kt0 * np.sqrt(r_ij * h)
    ct = gamma_t * m_ij
    ftx = -kt * p0 - ct * vtx
    fty = -kt * p1 - ct * vty
    ftz = -kt * p2 - ct * vtz
    cap = mu * abs(fn)
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    if ft2 > cap * cap:
        # sliding: Coulomb cap, and the spring is held at the cap so xi stays bounded
        ftx, fty, ftz = _scaled(ftx, fty, ftz, ft2, cap)
        p0, p1, p2 = _spring_at_cap(kt, p0, p1, p2, cap)
    return ftx, fty, ftz, p0, p1, p2


@njit(cache=True, fastmath=FMA, inline="always")
def _times(x0, x1, x2, s):
    """``(x0 s, x1 s, x2 s)``."""
    return x0 * s, x1 * s, x2 * s


@njit(cache=True, fastmath=FMA, inline="always", error_model="numpy")
def _scaled(fx, fy, fz, f2, cap):
    """``(fx, fy, fz)`` of squared length ``f2`` scaled to the length ``cap`` (unchanged when
    zero)."""
    if f2 > 0.0:
        return _times(fx, fy, fz, cap / np.sqrt(f2))
    return fx, fy, fz


@njit(cache=True, fastmath=FMA, inline="always", error_model="numpy")
def _spring_at_cap(kt, p0, p1, p2, cap):
    """The history ``p`` shortened so that its spring ``kt |p|`` is no more than ``cap``."""
    sp = kt * np.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    if sp > cap:
        return _times(p0, p1, p2, cap / sp)
    return p0, p1, p2


@njit(cache=True, fastmath=FMA, inline="always", error_model="numpy")
def _turn(x0, x1, x2, nx, ny, nz):
    """The stored displacement xi turned into the tangent plane of ``n``, its length kept."""
    # the projection p = xi - (xi.n) n shrinks it by the factor sqrt(1 - t),
    # t = (xi.n)^2/|xi|^2
    xn = x0 * nx + x1 * ny + x2 * nz
    p0 = x0 - xn * nx
    p1 = x1 - xn * ny
    p2 = x2 - xn * nz
    old2 = x0 * x0 + x1 * x1 + x2 * x2
    t = xn * xn * (1.0 / old2)      # (NaN for xi = 0: the exact branch, which keeps p)
    if t < SERIES_MAX:
        # the rescale (1 - t)^(-1/2) by its series (SERIES_MAX): no root waits on the normal
        s = 1.0 + t * (0.5 + 0.375 * t)
        p0, p1, p2 = _times(p0, p1, p2, s)
    else:
        new2 = p0 * p0 + p1 * p1 + p2 * p2
        if new2 > 0.0 and new2 != old2:
            p0, p1, p2 = _times(p0, p1, p2, np.sqrt(old2 / new2))
    return p0, p1, p2


@njit(cache=True, fastmath=FMA, inline="always", error_model="numpy")
def contact_stiffness(kt0, kn, hertz, ratio, r_ij, h):
    """The tangential stiffness k_t (N/m) of a contact: Mindlin's ``kt0 sqrt(R_ij h)`` when
    ``ratio`` is 0, else ``ratio`` times the normal secant stiffness F_n^e/h, ``kn sqrt(R_ij
    h)`` (Hertz) or ``kn R_ij`` (Hooke)."""
    if ratio == 0.0:
        return kt0 * np.sqrt(r_ij * h)
    if hertz:
        return ratio * (kn * np.sqrt(r_ij * h))
    return ratio * (kn * r_ij)


@njit(cache=True, fastmath=FMA, inline="always", error_model="numpy")
def _tangential_variant(kt, ct, mu, fe, fn, cap_mode, dashpot_in_cap, project, rescale_total,
                        nx, ny, nz, vtx, vty, vtz, x0, x1, x2, hist_dt):
    """Tangential force and updated history of one contact of a variant of the law
    (:class:`granular.engine.state.Law`; docs/physics.md, "Tangential law variants"): the
    contact's stiffness ``kt`` (N/m, :func:`contact_stiffness`), its dashpot ``ct = gamma_t
    m_ij`` (kg/s), ``mu``, the elastic and the total normal force ``fe``, ``fn`` (N) and the
    variant's flags; the rest as :func:`_tangential`."""
    if project:      # advanced, then projected on the tangent plane (its length not kept)
        p0 = x0 + vtx * hist_dt
        p1 = x1 + vty * hist_dt
        p2 = x2 + vtz * hist_dt
        pn = p0 * nx + p1 * ny + p2 * nz
        p0 -= pn * nx
        p1 -= pn * ny
        p2 -= pn * nz
    else:
        p0, p1, p2 = _turn(x0, x1, x2, nx, ny, nz)
        p0 += vtx * hist_dt
        p1 += vty * hist_dt
        p2 += vtz * hist_dt
    if cap_mode == CAP_TOTAL:
        cap = mu * abs(fn)
    elif cap_mode == CAP_ELASTIC:
        cap = mu * abs(fe)
    else:
        cap = mu * max(fn, 0.0)
    sx = -kt * p0          # the spring
    sy = -kt * p1
    sz = -kt * p2
    dx = -ct * vtx         # the dashpot
    dy = -ct * vty
    dz = -ct * vtz
    if dashpot_in_cap:
        ftx = sx + dx
        fty = sy + dy
        ftz = sz + dz
        ft2 = ftx * ftx + fty * fty + ftz * ftz
        if ft2 > cap * cap:
            ftx, fty, ftz = _scaled(ftx, fty, ftz, ft2, cap)
            if rescale_total:      # the spring is what the capped force leaves the dashpot
                p0 = (dx - ftx) / kt
                p1 = (dy - fty) / kt
                p2 = (dz - ftz) / kt
            else:
                p0, p1, p2 = _spring_at_cap(kt, p0, p1, p2, cap)
        return ftx, fty, ftz, p0, p1, p2
    s2 = sx * sx + sy * sy + sz * sz
    if s2 > cap * cap:     # sliding: the spring alone, at the cap, and no dashpot
        s = cap / np.sqrt(s2)
        fx, fy, fz = _times(sx, sy, sz, s)
        p0, p1, p2 = _times(p0, p1, p2, s)
        return fx, fy, fz, p0, p1, p2
    return sx + dx, sy + dy, sz + dz, p0, p1, p2


# -- pieces both row kernels share --------------------------------------------------------

@njit(cache=True, fastmath=FMA, inline="always")
def _pair_gap(pix, piy, piz, ri, pos, radius, j):
    """``(dx, dy, dz, R_j, R_i + R_j, |x_i - x_j|^2)`` of particle i (at ``pi*``, radius
    ``ri``) and its partner j."""
    dx = pix - pos[j, 0]
    dy = piy - pos[j, 1]
    dz = piz - pos[j, 2]
    rj = radius[j]
    rsum = ri + rj
    return dx, dy, dz, rj, rsum, dx * dx + dy * dy + dz * dz


@njit(cache=True, fastmath=FMA, inline="always", error_model="numpy")
def _pair_normal(dx, dy, dz, d2, rsum):
    """``(h, nx, ny, nz)``: the overlap (m) and the unit normal from j to i of a pair in touch
    (no check for a zero distance: it gives non-finite forces, which the guard reports)."""
    d = np.sqrt(d2)
    return rsum - d, dx / d, dy / d, dz / d


@njit(cache=True, fastmath=FMA, inline="always")
def _reduced(ri, rj, rsum, mi, mj):
    """``(R_ij, m_ij)``: the reduced radius (m) and mass (kg) of a pair."""
    return ri * rj / rsum, mi * mj / (mi + mj)


@njit(cache=True, fastmath=FMA, inline="always")
def _react(force, torque, j, jj, i1, fx, fy, fz, lj, cx, cy, cz, torques, far_j, far_f, n_far):
    """Subtract the pair's force from partner j (and, with ``torques``, its torque
    ``lj n x F_t``, from ``c = n x F_t``) when j is a row of this block (``j < i1``); else
    list them in ``far_j``, ``far_f`` for the caller to add. Returns the new length of that
    list. (The products are taken where they are used, so that each fuses into its sum.)"""
    if jj < i1:
        force[j, 0] -= fx
        force[j, 1] -= fy
        force[j, 2] -= fz
        if torques:
            torque[j, 0] -= lj * cx
            torque[j, 1] -= lj * cy
            torque[j, 2] -= lj * cz
        return n_far
    far_j[n_far] = jj
    far_f[n_far, 0] = fx
    far_f[n_far, 1] = fy
    far_f[n_far, 2] = fz
    if torques:
        far_f[n_far, 3] = lj * cx
        far_f[n_far, 4] = lj * cy
        far_f[n_far, 5] = lj * cz
    return n_far + 1


@njit(cache=True, fastmath=FMA, inline="always")
def _record(rec, n, first, second, fx, fy, fz, cx, cy, cz, x0, x1, x2):
    """Write contact ``n`` of :class:`granular.engine.state.Records`: its particles, the
    force on first (N), the contact point (m) and xi (m). Returns ``n + 1``."""
    rec.first[n] = first
    rec.second[n] = second
    rec.force[n, 0] = fx
    rec.force[n, 1] = fy
    rec.force[n, 2] = fz
    rec.point[n, 0] = cx
    rec.point[n, 1] = cy
    rec.point[n, 2] = cz
    rec.xi[n, 0] = x0
    rec.xi[n, 1] = x1
    rec.xi[n, 2] = x2
    return n + 1


@njit(cache=True, fastmath=FMA, inline="always")
def _wall_gap(pix, piy, piz, normal, offset, k):
    """``(nx, ny, nz, dist)``: wall k's inward normal and the signed distance (m) of the
    centre from its plane (``normal``, ``offset`` of :class:`granular.engine.state.Walls`)."""
    nx = normal[k, 0]
    ny = normal[k, 1]
    nz = normal[k, 2]
    return nx, ny, nz, pix * nx + piy * ny + piz * nz - offset[k]


@njit(cache=True, fastmath=FMA, inline="always")
def _not_zero(x0, x1, x2):
    """False only when all three are +0.0 (bit for bit: -0.0 counts as not zero), so that
    skipping the write of zeros over them leaves the same bits."""
    return (x0 != 0.0 or x1 != 0.0 or x2 != 0.0 or np.signbit(x0) or np.signbit(x1)
            or np.signbit(x2))


@njit(cache=True, fastmath=FMA, inline="always")
def _worst_overlap(h, rmin, i, worst, worst_p):
    """``(worst, worst_p)`` updated with particle i's overlap ``h`` over ``rmin``; divides only
    when it may be a new maximum (the margin is far above rounding, so no case where
    ``h / rmin > worst`` is missed)."""
    if h > worst * rmin * 0.999999:
        ratio = h / rmin
        if ratio > worst:
            return ratio, i
    return worst, worst_p


@njit(cache=True, fastmath=FMA, inline="always")
def _worst_wall(h, ri, i, worst, worst_p):
    """``(worst, worst_p)`` updated with a wall overlap ``h`` of particle i (radius ``ri``)."""
    ratio = h / ri
    if ratio > worst:
        return ratio, i
    return worst, worst_p


@njit(cache=True, fastmath=FMA, inline="always")
def _prefetch_ahead(i, start, nbr, radius, mass, pos, vel, force):
    """Prefetch (:func:`granular.engine.prefetch.prefetch`) the state of the furthest partner
    of row ``i + ROWS_AHEAD`` of the list ``start``, ``nbr`` (the rows are sorted: its last
    entry, which is usually the first row to reach that particle). Returns that particle, or
    -1 when the row is past the list or empty."""
    r = i + ROWS_AHEAD
    if r >= start.shape[0] - 1 or start[r + 1] == start[r]:
        return -1
    q = nbr[start[r + 1] - 1]
    prefetch(radius, q)
    prefetch(mass, q)
    prefetch(pos, 3 * q)
    prefetch(vel, 3 * q)
    prefetch(force, 3 * q)
    return q


# -- the kernels --------------------------------------------------------------------------

@njit(cache=True, fastmath=FMA)
def count_contacts(p, nl, w):
    """Number of the contacts the kernels record at this state (pairs of the list in touch,
    then particle-wall contacts): the size of the record arrays. The tests are the kernels'
    own, negated as they are written there (a NaN distance counts, as it is recorded)."""
    pos, radius, start, nbr, normal, offset = p.pos, p.radius, nl.start, nl.j, w.normal, w.offset
    m = 0
    for i in range(pos.shape[0]):
        for k in range(start[i], start[i + 1]):
            _, _, _, _, rsum, d2 = _pair_gap(pos[i, 0], pos[i, 1], pos[i, 2], radius[i], pos,
                                             radius, nbr[k])
            if not d2 >= rsum * rsum:
                m += 1
        for k in range(offset.shape[0]):
            dist = _wall_gap(pos[i, 0], pos[i, 1], pos[i, 2], normal, offset, k)[3]
            if not radius[i] - dist <= 0.0:
                m += 1
    return m


@njit(cache=True, fastmath=FMA, error_model="numpy")
def frictional_rows(i0, i1, p, nl, w, law, hist_dt, update_history, wall_force, rec,
                    far_j, far_f):
    """Contact forces (N) and torques (N m) of the general law over the rows
    ``i0 <= i < i1`` of the neighbour list (their pairs and their wall contacts), added to
    ``p.force``, ``p.torque`` and ``wall_force`` (W, 3).

    A row adds to its particle i and to partners j > i, never to a particle before ``i0``.
    The reactions on partners past the rows (``j >= i1``) are not added but listed, in row
    order, in ``far_j`` (their particle) and ``far_f`` (``-F`` and the torque on j, 6
    columns) for the caller to add: a block of rows then writes only its own particles. The
    tangential history ``nl.xi``, ``w.xi`` is advanced by ``hist_dt`` (s) and written back
    when ``update_history``. When ``rec`` has room the contacts are recorded. Wall k is
    tested against particle i only where bit k of ``w.mask[i]`` is set
    (:func:`granular.engine.neighbours.wall_mask`). Returns ``(n_recorded,
    max_overlap_ratio, particle_of_max, n_far)``, the ratio being h over the smaller radius.

    Written for the cost per pair. Two steps are the law rewritten, equal to it to rounding
    (tests/engine/test_contact.py checks the pass against the law written plainly): the
    normal relative velocity is the centres' alone, as the spin's part is tangent; and the
    history's rescale after its projection is a series where that is exact to rounding
    (:data:`SERIES_MAX`). The pass is bound by the latency of its square roots and
    divisions, and the rescale's root and division wait on the normal's (they need the
    normal, which needs its own root and division), so the series, which needs neither,
    shortens that chain (benchmarks/README.md, "Where the frictional step goes"). The rest is
    the law's own operations, in the plain loop's order, bit for bit: particle i's state is
    read once per row and its force and torque summed in registers, in the same order as into
    the arrays (no partner of the row is i itself); the partner and list indices are unsigned
    and the rows start at 0 or later, so no index needs a negative-index correction; the
    largest overlap ratio is only divided out when it may be a new maximum; a wall slot's
    history that is already zero is not written again (most stay zero), while a pair's is
    zeroed whenever apart (the list's history lines are written for its contacts anyway).
    The groups' fields are bound once here: a field read in the loops would be counted in
    and out of numba's reference counts at every read.
    """
    pos, vel, omega, radius, mass = p.pos, p.vel, p.omega, p.radius, p.mass
    force, torque = p.force, p.torque
    start, nbr, xi_pair = nl.start, nl.j, nl.xi
    normal, offset, w_vel, w_mask, xi_wall = w.normal, w.offset, w.vel, w.mask, w.xi
    w_law = w.law
    kn, hertz, gamma_n = law.kn, law.hertz, law.gamma_n
    kt, gamma_t, mu = law.kt, law.gamma_t, law.mu
    variant, cap_mode, in_cap = law.variant, law.cap, law.dashpot_in_cap
    project, rescale_total, ratio = law.project, law.rescale_total, law.stiffness_ratio
    n_walls = offset.shape[0]
    far = pos.shape[0] >= MIN_PARTICLES      # the state outgrows the caches: prefetch
    record = rec.first.shape[0] > 0
    n_rec = 0
    n_far = 0
    worst = 0.0
    worst_p = -1
    for i in range(max(i0, 0), i1):
        if far:
            ahead = _prefetch_ahead(i, start, nbr, radius, mass, pos, vel, force)
            if ahead >= 0:
                prefetch(omega, 3 * ahead)
                prefetch(torque, 3 * ahead)
        ri = radius[i]
        mi = mass[i]
        pix, piy, piz = pos[i, 0], pos[i, 1], pos[i, 2]
        uix, uiy, uiz = vel[i, 0], vel[i, 1], vel[i, 2]
        oix, oiy, oiz = omega[i, 0], omega[i, 1], omega[i, 2]
        fix, fiy, fiz = force[i, 0], force[i, 1], force[i, 2]
        tix, tiy, tiz = torque[i, 0], torque[i, 1], torque[i, 2]
        for kk in range(start[i], start[i + 1]):
            k = np.uint64(kk)
            jj = nbr[k]
            j = np.uint64(jj)
            dx, dy, dz, rj, rsum, d2 = _pair_gap(pix, piy, piz, ri, pos, radius, j)
            if d2 >= rsum * rsum:
                if update_history:
                    xi_pair[k, 0] = 0.0
                    xi_pair[k, 1] = 0.0
                    xi_pair[k, 2] = 0.0
                continue
            h, nx, ny, nz = _pair_normal(dx, dy, dz, d2, rsum)
            r_ij, m_ij = _reduced(ri, rj, rsum, mi, mass[j])
            li = -(ri - 0.5 * h)       # lever of i along n
            lj = rj - 0.5 * h          # lever of j along n
            # relative contact velocity v = u_i - u_j + (l_i w_i - l_j w_j) x n (d_c = l n):
            # the spin part is tangent, so v_n is the centres' alone (as frictionless_rows)
            ux = uix - vel[j, 0]
            uy = uiy - vel[j, 1]
            uz = uiz - vel[j, 2]
            vn = ux * nx + uy * ny + uz * nz
            wx = li * oix - lj * omega[j, 0]
            wy = li * oiy - lj * omega[j, 1]
            wz = li * oiz - lj * omega[j, 2]
            fn = normal_elastic(kn, hertz, r_ij, h) - gamma_n * m_ij * vn
            vtx = ux - vn * nx + (wy * nz - wz * ny)
            vty = uy - vn * ny + (wz * nx - wx * nz)
            vtz = uz - vn * nz + (wx * ny - wy * nx)
            if variant:
                ftx, fty, ftz, x0, x1, x2 = _tangential_variant(
                    contact_stiffness(kt, kn, hertz, ratio, r_ij, h), gamma_t * m_ij, mu,
                    _elastic_apart(kn, hertz, r_ij, h), fn, cap_mode, in_cap, project,
                    rescale_total, nx, ny, nz, vtx, vty, vtz, xi_pair[k, 0], xi_pair[k, 1],
                    xi_pair[k, 2], hist_dt)
            else:
                ftx, fty, ftz, x0, x1, x2 = _tangential(
                    kt, gamma_t, mu, r_ij, m_ij, h, fn, nx, ny, nz, vtx, vty, vtz,
                    xi_pair[k, 0], xi_pair[k, 1], xi_pair[k, 2], hist_dt)
            if update_history:
                xi_pair[k, 0] = x0
                xi_pair[k, 1] = x1
                xi_pair[k, 2] = x2
            fx = fn * nx + ftx
            fy = fn * ny + fty
            fz = fn * nz + ftz
            fix += fx
            fiy += fy
            fiz += fz
            # d_ci x F = li n x F_t (the normal part has no moment); d_cj x (-F) = -lj n x F_t
            cx = ny * ftz - nz * fty
            cy = nz * ftx - nx * ftz
            cz = nx * fty - ny * ftx
            tix += li * cx
            tiy += li * cy
            tiz += li * cz
            n_far = _react(force, torque, j, jj, i1, fx, fy, fz, lj, cx, cy, cz, True, far_j,
                           far_f, n_far)
            worst, worst_p = _worst_overlap(h, min(ri, rj), i, worst, worst_p)
            if record:
                n_rec = _record(rec, n_rec, i, jj, fx, fy, fz, pix + li * nx, piy + li * ny,
                                piz + li * nz, x0, x1, x2)
        near = w_mask[i]            # the walls close enough to touch before the next rebuild
        for kw in range(n_walls if near != 0 else 0):
            if near & (1 << kw) == 0:
                continue
            nx, ny, nz, dist = _wall_gap(pix, piy, piz, normal, offset, kw)
            h = ri - dist
            if h <= 0.0:
                if update_history and _not_zero(xi_wall[i, kw, 0], xi_wall[i, kw, 1],
                                                xi_wall[i, kw, 2]):
                    xi_wall[i, kw, 0] = 0.0
                    xi_wall[i, kw, 1] = 0.0
                    xi_wall[i, kw, 2] = 0.0
                continue
            li = -dist                 # lever to the wall plane along n
            ux = uix - w_vel[kw, 0]    # (the spin part is tangent, as for a pair)
            uy = uiy - w_vel[kw, 1]
            uz = uiz - w_vel[kw, 2]
            vn = ux * nx + uy * ny + uz * nz
            fn = (normal_elastic(w_law[kw, WALL_KN], hertz, ri, h)
                  - w_law[kw, WALL_GAMMA_N] * mi * vn)
            vtx = ux - vn * nx + li * (oiy * nz - oiz * ny)
            vty = uy - vn * ny + li * (oiz * nx - oix * nz)
            vtz = uz - vn * nz + li * (oix * ny - oiy * nx)
            if variant:
                ftx, fty, ftz, x0, x1, x2 = _tangential_variant(
                    contact_stiffness(w_law[kw, WALL_KT], w_law[kw, WALL_KN], hertz, ratio, ri,
                                      h), w_law[kw, WALL_GAMMA_T] * mi, w_law[kw, WALL_MU],
                    _elastic_apart(w_law[kw, WALL_KN], hertz, ri, h), fn, cap_mode, in_cap,
                    project, rescale_total, nx, ny, nz, vtx, vty, vtz, xi_wall[i, kw, 0],
                    xi_wall[i, kw, 1], xi_wall[i, kw, 2], hist_dt)
            else:
                ftx, fty, ftz, x0, x1, x2 = _tangential(
                    w_law[kw, WALL_KT], w_law[kw, WALL_GAMMA_T], w_law[kw, WALL_MU], ri, mi, h,
                    fn, nx, ny, nz, vtx, vty, vtz, xi_wall[i, kw, 0], xi_wall[i, kw, 1],
                    xi_wall[i, kw, 2], hist_dt)
            if update_history:
                xi_wall[i, kw, 0] = x0
                xi_wall[i, kw, 1] = x1
                xi_wall[i, kw, 2] = x2
            fx = fn * nx + ftx
            fy = fn * ny + fty
            fz = fn * nz + ftz
            fix += fx
            fiy += fy
            fiz += fz
            wall_force[kw, 0] -= fx
            wall_force[kw, 1] -= fy
            wall_force[kw, 2] -= fz
            tix += li * (ny * ftz - nz * fty)
            tiy += li * (nz * ftx - nx * ftz)
            tiz += li * (nx * fty - ny * ftx)
            worst, worst_p = _worst_wall(h, ri, i, worst, worst_p)
            if record:
                n_rec = _record(rec, n_rec, i, -1 - kw, fx, fy, fz, pix + li * nx,
                                piy + li * ny, piz + li * nz, x0, x1, x2)
        force[i, 0] = fix
        force[i, 1] = fiy
        force[i, 2] = fiz
        torque[i, 0] = tix
        torque[i, 1] = tiy
        torque[i, 2] = tiz
    return n_rec, worst, worst_p, n_far


@njit(cache=True, fastmath=FMA, error_model="numpy")
def frictionless_rows(i0, i1, p, nl, w, law, wall_force, rec, far_j, far_f):
    """The normal contact forces (N) of a frictionless scene (mu = 0) over the rows
    ``i0 <= i < i1``: :func:`frictional_rows` without tangential force, history, rotation or
    torque (``far_f`` columns 3-5 unused, records' xi zero). Every wall is tested: that is
    cheaper here than reading the wall mask."""
    pos, vel, radius, mass, force = p.pos, p.vel, p.radius, p.mass, p.force
    start, nbr = nl.start, nl.j
    normal, offset, w_vel, w_law = w.normal, w.offset, w.vel, w.law
    kn, hertz, gamma_n = law.kn, law.hertz, law.gamma_n
    n_walls = offset.shape[0]
    far = pos.shape[0] >= MIN_PARTICLES      # the state outgrows the caches: prefetch
    record = rec.first.shape[0] > 0
    n_rec = 0
    n_far = 0
    worst = 0.0
    worst_p = -1
    for i in range(max(i0, 0), i1):
        if far:
            _prefetch_ahead(i, start, nbr, radius, mass, pos, vel, force)
        ri = radius[i]
        mi = mass[i]
        pix, piy, piz = pos[i, 0], pos[i, 1], pos[i, 2]
        uix, uiy, uiz = vel[i, 0], vel[i, 1], vel[i, 2]
        fix, fiy, fiz = force[i, 0], force[i, 1], force[i, 2]
        for kk in range(start[i], start[i + 1]):
            k = np.uint64(kk)
            jj = nbr[k]
            j = np.uint64(jj)
            dx, dy, dz, rj, rsum, d2 = _pair_gap(pix, piy, piz, ri, pos, radius, j)
            if d2 >= rsum * rsum:
                continue
            h, nx, ny, nz = _pair_normal(dx, dy, dz, d2, rsum)
            r_ij, m_ij = _reduced(ri, rj, rsum, mi, mass[j])
            vn = ((uix - vel[j, 0]) * nx + (uiy - vel[j, 1]) * ny + (uiz - vel[j, 2]) * nz)
            fn = normal_elastic(kn, hertz, r_ij, h) - gamma_n * m_ij * vn
            fx = fn * nx
            fy = fn * ny
            fz = fn * nz
            fix += fx
            fiy += fy
            fiz += fz
            n_far = _react(force, force, j, jj, i1, fx, fy, fz, 0.0, 0.0, 0.0, 0.0, False,
                           far_j, far_f, n_far)
            worst, worst_p = _worst_overlap(h, min(ri, rj), i, worst, worst_p)
            if record:
                li = -(ri - 0.5 * h)
                n_rec = _record(rec, n_rec, i, jj, fx, fy, fz, pix + li * nx, piy + li * ny,
                                piz + li * nz, 0.0, 0.0, 0.0)
        for kw in range(n_walls):
            nx, ny, nz, dist = _wall_gap(pix, piy, piz, normal, offset, kw)
            h = ri - dist
            if h <= 0.0:
                continue
            vn = ((uix - w_vel[kw, 0]) * nx + (uiy - w_vel[kw, 1]) * ny
                  + (uiz - w_vel[kw, 2]) * nz)
            fn = (normal_elastic(w_law[kw, WALL_KN], hertz, ri, h)
                  - w_law[kw, WALL_GAMMA_N] * mi * vn)
            fx = fn * nx
            fy = fn * ny
            fz = fn * nz
            fix += fx
            fiy += fy
            fiz += fz
            wall_force[kw, 0] -= fx
            wall_force[kw, 1] -= fy
            wall_force[kw, 2] -= fz
            worst, worst_p = _worst_wall(h, ri, i, worst, worst_p)
            if record:
                n_rec = _record(rec, n_rec, i, -1 - kw, fx, fy, fz, pix - dist * nx,
                                piy - dist * ny, piz - dist * nz, 0.0, 0.0, 0.0)
        force[i, 0] = fix
        force[i, 1] = fiy
        force[i, 2] = fiz
    return n_rec, worst, worst_p, n_far


@njit(cache=True, fastmath=FMA)
def forces(p, nl, w, law, hist_dt, update_history, rec):
    """Reset and fill ``p.force``, ``p.torque`` and ``w.force`` with the contact forces of the
    state, on one thread; the history advanced by ``hist_dt`` (s) when ``update_history``,
    the contacts recorded into ``rec`` when it has room. Returns ``(n_recorded,
    max_overlap_ratio, particle_of_max)``."""
    p.force[:] = 0.0
    p.torque[:] = 0.0
    w.force[:] = 0.0
    no_far_j = np.zeros(0, dtype=np.int64)
    no_far_f = np.zeros((0, 6))
    n = p.pos.shape[0]
    if law.frictional:
        r = frictional_rows(0, n, p, nl, w, law, hist_dt, update_history, w.force, rec,
                            no_far_j, no_far_f)
    else:
        r = frictionless_rows(0, n, p, nl, w, law, w.force, rec, no_far_j, no_far_f)
    return r[0], r[1], r[2]


@njit(cache=True, fastmath=FMA)
def far_capacity(nl, blocks):
    """The most pairs of one row block whose partner lies past the block (``j >=`` its end):
    the room :func:`forces_blocks` needs per block in its lists of far reactions."""
    start, nbr = nl.start, nl.j
    most = 0
    for b in range(blocks.shape[0] - 1):
        m = 0
        for k in range(start[blocks[b]], start[blocks[b + 1]]):
            if nbr[k] >= blocks[b + 1]:
                m += 1
        most = max(most, m)
    return most


@njit(cache=True, fastmath=FMA, parallel=True)
def forces_blocks(p, nl, w, law, hist_dt, update_history, blocks):
    """:func:`forces` (no records) with the row blocks ``blocks.rows[b]:blocks.rows[b+1]`` of
    :class:`granular.engine.state.Blocks` in parallel.

    Race-free scatter: a row adds its pair's force to i and its reaction to j > i. Each
    block first zeroes and then fills its own particles only (its rows and their partners
    inside the block); the reactions on particles past the block go to the block's own list
    ``blocks.far_j[b]``, ``blocks.far_f[b]`` (``blocks.n_far[b]`` of them) and its wall
    forces to ``blocks.wall[b]``. Then, serially and in block order, the lists are
    subtracted from their particles and the wall forces summed. So every sum is taken in an
    order fixed by the list and the blocks: the same bits on every run with the same
    blocks, the serial sums up to their order. The torques are left as they are when
    frictionless. Each block's largest overlap ratio and its particle go to
    ``blocks.worst[b]``, ``blocks.worst_p[b]``. The history is advanced as in the serial
    kernels (each pair and wall contact belongs to one row, so to one block). Returns
    ``(max_overlap_ratio, particle)`` as :func:`forces` does.
    """
    # (a prange body reads no field of a group: numba's parfors mistype that; they are
    # taken out here, and the groups are only passed on to the row kernels)
    rows, far_j, far_f, n_far = blocks.rows, blocks.far_j, blocks.far_f, blocks.n_far
    acc_wall, worst, worst_p = blocks.wall, blocks.worst, blocks.worst_p
    frictional = law.frictional
    force, torque = p.force, p.torque
    nb = rows.shape[0] - 1
    none = Records(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros((0, 3)),
                   np.zeros((0, 3)), np.zeros((0, 3)))     # no contact records in parallel
    for b in prange(nb):
        i0 = rows[b]
        i1 = rows[b + 1]
        for i in range(i0, i1):
            for d in range(3):
                force[i, d] = 0.0
        if frictional:
            for i in range(i0, i1):
                for d in range(3):
                    torque[i, d] = 0.0
        wf = acc_wall[b]
        for k in range(wf.shape[0]):
            for d in range(3):
                wf[k, d] = 0.0
        if frictional:
            r = frictional_rows(i0, i1, p, nl, w, law, hist_dt, update_history, wf, none,
                                far_j[b], far_f[b])
        else:
            r = frictionless_rows(i0, i1, p, nl, w, law, wf, none, far_j[b], far_f[b])
        worst[b] = r[1]
        worst_p[b] = r[2]
        n_far[b] = r[3]
    for b in range(nb):
        for e in range(n_far[b]):
            j = far_j[b, e]
            for d in range(3):
                force[j, d] -= far_f[b, e, d]
            if frictional:
                for d in range(3):
                    torque[j, d] -= far_f[b, e, 3 + d]
    wall_force = w.force
    for k in range(wall_force.shape[0]):
        for d in range(3):
            s = acc_wall[0, k, d]
            for b in range(1, nb):
                s += acc_wall[b, k, d]
            wall_force[k, d] = s
    best = 0.0
    best_p = -1
    for b in range(nb):        # the serial rule: the first strictly larger ratio wins
        if worst[b] > best:
            best = worst[b]
            best_p = worst_p[b]
    return best, best_p


# -- the law's energy ---------------------------------------------------------------------

@njit(cache=True, fastmath=FMA, inline="always")
def _normal_energy(kn, hertz, r_ij, h):
    """Energy (J) of the normal spring at overlap ``h``: (2/5) or (1/2) kn R^(2-a) h^(1+a)."""
    if hertz:
        return 0.4 * kn * np.sqrt(r_ij * h) * h * h
    return 0.5 * kn * r_ij * h * h


@njit(cache=True, fastmath=FMA, inline="always")
def _tangential_energy(kt, kn, hertz, ratio, r_ij, h, x0, x1, x2):
    """Energy (J) of the tangential spring stretched by xi: k_t = kt sqrt(R h), or with a
    ``ratio`` that of :func:`contact_stiffness`."""
    if ratio == 0.0:
        return 0.5 * kt * np.sqrt(r_ij * h) * (x0 ** 2 + x1 ** 2 + x2 ** 2)
    return 0.5 * contact_stiffness(kt, kn, hertz, ratio, r_ij, h) * (x0 ** 2 + x1 ** 2
                                                                      + x2 ** 2)


@njit(cache=True, fastmath=FMA, error_model="numpy")
def elastic_energy(p, nl, w, law):
    """Elastic energy (J) stored in the contacts of the current state, for the energy guard
    (:mod:`granular.engine.guard`).

    Normal: the work of ``F_n^e`` from contact onset, ``kn R_ij^(2-alpha) h^(alpha+1)/
    (alpha+1)``; tangential (frictional scenes): ``k_t |xi|^2/2`` with ``k_t = kt sqrt(R_ij h)``
    at the current overlap (exact for a fixed overlap; the spring's stiffness follows h, so
    this part is an estimate). The contacts, overlaps and reduced radii are the force
    kernels' own (:func:`_pair_gap`, :func:`_pair_normal`, :func:`_reduced`,
    :func:`_wall_gap`; the normals and reduced masses they also give are not used).
    """
    pos, radius, mass, start, nbr, xi_pair = p.pos, p.radius, p.mass, nl.start, nl.j, nl.xi
    normal, offset, xi_wall, w_law = w.normal, w.offset, w.xi, w.law
    kn, kt, hertz, frictional = law.kn, law.kt, law.hertz, law.frictional
    ratio = law.stiffness_ratio
    e = 0.0
    for i in range(pos.shape[0]):
        ri = radius[i]
        pix, piy, piz = pos[i, 0], pos[i, 1], pos[i, 2]
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            dx, dy, dz, rj, rsum, d2 = _pair_gap(pix, piy, piz, ri, pos, radius, j)
            if d2 >= rsum * rsum:
                continue
            h = _pair_normal(dx, dy, dz, d2, rsum)[0]
            r_ij = _reduced(ri, rj, rsum, mass[i], mass[j])[0]
            e += _normal_energy(kn, hertz, r_ij, h)
            if frictional:   # (a frictionless run has no history to index)
                e += _tangential_energy(kt, kn, hertz, ratio, r_ij, h, xi_pair[k, 0],
                                        xi_pair[k, 1], xi_pair[k, 2])
        for k in range(offset.shape[0]):
            h = ri - _wall_gap(pix, piy, piz, normal, offset, k)[3]
            if h <= 0.0:
                continue
            e += _normal_energy(w_law[k, WALL_KN], hertz, ri, h)
            if frictional:
                e += _tangential_energy(w_law[k, WALL_KT], w_law[k, WALL_KN], hertz, ratio, ri,
                                        h, xi_wall[i, k, 0], xi_wall[i, k, 1],
                                        xi_wall[i, k, 2])
    return e
