"""Contact forces of the paper's visco-elastic model (Eq. 5) and their torques (Eq. 4).

Units: SI throughout (m, kg, s, N, N m). Sign conventions, used everywhere in the package:

- For a pair (i, j) with i < j the unit normal ``n = (x_i - x_j)/|x_i - x_j|`` points from j
  to i; the overlap ``h = R_i + R_j - |x_i - x_j|`` is positive in contact.
- ``F`` is the force on i from j; j receives ``-F``. Torque on i is ``d_ci x F`` (Eq. 4),
  with the lever ``d_ci = C - x_i`` from the centre to the contact point C.
- The contact point of a pair is the middle of the overlap, ``C = x_i - (R_i - h/2) n``.
  Against a rigid plane wall the whole overlap belongs to the particle, so C is the foot of
  the perpendicular on the wall plane, ``C = x_i - (R_i - h) n``, with n the wall's inward
  normal (from the wall to the particle). This departs from a literal ``R_i - h/2`` so that the
  whole-box average of Eq. 1 meets the wall reactions on the wall planes (README, "Design").
- Walls are planes ``n_w . x = d_w`` with inward unit normal ``n_w``; a wall is the ``j`` side
  of its contacts with ``R_ij = R_i`` and ``m_ij = m_i``. ``wall_force`` accumulates the force
  the particles exert on each wall (``-F`` of each wall contact).

The law (DESIGN.md, "Physics", resolving Eq. 5):

    F_n^e  = (2/3) E/(1-nu^2) R_ij^(2-alpha) h^alpha n        alpha = 1 (Hooke) or 3/2 (Hertz)
    F_n^v  = -gamma_n m_ij v_n
    F_t^st = -(8/3) G sqrt(R_ij h)/(2-nu) xi - gamma_t m_ij v_t,    xi = int v_t dt
    |F_t|  = min(|F_t^st|, mu |F_n^e + F_n^v|)

``xi`` is kept per contact, turned into the current tangent plane each step (its length kept),
and rescaled while sliding so that the spring alone stays at the Coulomb cap. A contact ends
when ``h`` returns to zero; the normal force may pull briefly before that (the linear
spring-dashpot's classical rule, which gives ``e = exp(-gamma_n t_c/2)``).

The kernels are numba functions over structure-of-arrays inputs. ``forces_frictional`` is
the general law; ``forces_frictionless`` is the same law with ``mu = 0`` and no tangential
history, rotation or torque, which a frictionless scene does not need. Both give the same
forces (bit for bit) for ``mu = 0``. Each is a loop over the rows of the neighbour list
(``frictional_rows``, ``frictionless_rows`` take a range of rows); :func:`forces_blocks` runs
fixed blocks of rows in parallel, each writing only its own particles and listing the
reactions on the others, which are then added in block order (:mod:`granular.parallel`:
deterministic for a given thread count, the serial result up to the order of summation).
From :data:`granular.prefetch.MIN_PARTICLES` particles on, each row also prefetches the state
of the furthest partner of the row :data:`granular.prefetch.ROWS_AHEAD` rows on, which a row
reaches before the hardware prefetchers do (:mod:`granular.prefetch`; no value changes).
"""

import numpy as np
from numba import njit, prange

from ._kernel_cache import lock_numba_cache
from .prefetch import MIN_PARTICLES, ROWS_AHEAD, prefetch

lock_numba_cache()   # saves to numba's cache one process at a time (granular._kernel_cache)

# The kernels let LLVM fuse a multiply and an add into one FMA instruction (numba's fastmath
# flag "contract" alone: no reassociation, no approximate division or root, so every sum is
# still taken in the order written). The law and the integrators are chains of a*b + c:
# 1.12-1.16x on the whole step (paper scene, both schemes, mu 0 and 0.3; A/B in one process).
# A fused result is rounded once instead of twice, so the bits depend on the CPU having FMA
# (every x86-64 since 2013, every ARMv8): runs are reproducible on a machine, and differ
# across machines by rounding, as a change of summation order makes them differ.
FMA = {"contract"}


@njit(cache=True, fastmath=FMA, inline="always")
def normal_elastic(kn_coef, hertz, r_ij, h):
    """Magnitude of F_n^e (N) for overlap ``h`` (m): ``kn_coef R_ij^(2-alpha) h^alpha``."""
    if hertz:
        return kn_coef * np.sqrt(r_ij * h) * h
    return kn_coef * r_ij * h


@njit(cache=True, fastmath=FMA, inline="always", error_model="numpy")
def _tangential(kt_coef, gamma_t, mu, r_ij, m_ij, h, fn, nx, ny, nz,
                vtx, vty, vtz, x0, x1, x2, hist_dt):
    """Tangential force and updated history of one contact.

    ``fn`` is the signed normal force along n (N); ``v_t`` (m/s) the tangential relative
    velocity; ``x0..x2`` the stored tangential displacement xi (m). Returns
    ``(ftx, fty, ftz, xi0, xi1, xi2)``.
    """
    # turn the stored displacement into the current tangent plane, keeping its length
    xn = x0 * nx + x1 * ny + x2 * nz
    p0 = x0 - xn * nx
    p1 = x1 - xn * ny
    p2 = x2 - xn * nz
    old2 = x0 * x0 + x1 * x1 + x2 * x2
    new2 = p0 * p0 + p1 * p1 + p2 * p2
    if new2 > 0.0 and new2 != old2:
        s = np.sqrt(old2 / new2)
        p0 *= s
        p1 *= s
        p2 *= s
    p0 += vtx * hist_dt
    p1 += vty * hist_dt
    p2 += vtz * hist_dt
    kt = kt_coef * np.sqrt(r_ij * h)
    ct = gamma_t * m_ij
    ftx = -kt * p0 - ct * vtx
    fty = -kt * p1 - ct * vty
    ftz = -kt * p2 - ct * vtz
    cap = mu * abs(fn)
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    if ft2 > cap * cap:
        # sliding: Coulomb cap, and the spring is held at the cap so xi stays bounded
        if ft2 > 0.0:
            s = cap / np.sqrt(ft2)
            ftx *= s
            fty *= s
            ftz *= s
        sp = kt * np.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
        if sp > cap:
            s = cap / sp
            p0 *= s
            p1 *= s
            p2 *= s
    return ftx, fty, ftz, p0, p1, p2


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
def _prefetch_ahead(i, nl_start, nl_j, radius, mass, pos, vel, force):
    """Prefetch (:func:`granular.prefetch.prefetch`) the state of the furthest partner of row
    ``i + ROWS_AHEAD`` (the rows are sorted: its last entry, which is usually the first row to
    reach that particle). Returns that particle, or -1 when the row is past the list or
    empty."""
    r = i + ROWS_AHEAD
    if r >= nl_start.shape[0] - 1 or nl_start[r + 1] == nl_start[r]:
        return -1
    p = nl_j[nl_start[r + 1] - 1]
    prefetch(radius, p)
    prefetch(mass, p)
    prefetch(pos, 3 * p)
    prefetch(vel, 3 * p)
    prefetch(force, 3 * p)
    return p


@njit(cache=True, fastmath=FMA)
def count_contacts(pos, radius, nl_start, nl_j, w_normal, w_offset):
    """Number of the contacts the kernels record at this state (pairs of the list in touch,
    then particle-wall contacts): the size of the record arrays. The tests are the kernels'
    own, negated as they are written there (a NaN distance counts, as it is recorded)."""
    n = pos.shape[0]
    m = 0
    for i in range(n):
        for k in range(nl_start[i], nl_start[i + 1]):
            j = nl_j[k]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            dz = pos[i, 2] - pos[j, 2]
            rsum = radius[i] + radius[j]
            if not dx * dx + dy * dy + dz * dz >= rsum * rsum:
                m += 1
        for w in range(w_offset.shape[0]):
            dist = (pos[i, 0] * w_normal[w, 0] + pos[i, 1] * w_normal[w, 1]
                    + pos[i, 2] * w_normal[w, 2] - w_offset[w])
            if not radius[i] - dist <= 0.0:
                m += 1
    return m


@njit(cache=True, fastmath=FMA)
def forces_frictional(pos, vel, omega, radius, mass, nl_start, nl_j, xi_pair,
                      w_normal, w_offset, w_vel, w_mask, xi_wall,
                      kn_coef, kt_coef, hertz, gamma_n, gamma_t, mu, hist_dt,
                      force, torque, wall_force, update_history,
                      rec_first, rec_second, rec_force, rec_point, rec_xi):
    """Accumulate contact forces (N) and torques (N m) of the general law.

    ``force``, ``torque`` (N,3) and ``wall_force`` (W,3) are added to, not reset. The
    tangential history ``xi_pair`` (P,3) and ``xi_wall`` (N,W,3) is advanced by
    ``hist_dt`` and written back when ``update_history``. When ``rec_first`` has room the
    contacts are also recorded: first, second (``-1-w`` for wall w of this list), force on
    first, contact point, xi. Wall w is tested against particle i only where bit w of
    ``w_mask[i]`` is set (:func:`granular.neighbours.wall_mask`). Returns ``(n_recorded,
    max_overlap_ratio, particle_of_max)`` where the ratio is h over the smaller radius.
    """
    r = frictional_rows(0, pos.shape[0], pos, vel, omega, radius, mass, nl_start, nl_j,
                        xi_pair, w_normal, w_offset, w_vel, w_mask, xi_wall,
                        kn_coef, kt_coef, hertz, gamma_n, gamma_t, mu, hist_dt,
                        force, torque, wall_force, update_history,
                        rec_first, rec_second, rec_force, rec_point, rec_xi,
                        np.zeros(0, dtype=np.int64), np.zeros((0, 6)))
    return r[0], r[1], r[2]


@njit(cache=True, fastmath=FMA, error_model="numpy")
def frictional_rows(i0, i1, pos, vel, omega, radius, mass, nl_start, nl_j, xi_pair,
                    w_normal, w_offset, w_vel, w_mask, xi_wall,
                    kn_coef, kt_coef, hertz, gamma_n, gamma_t, mu, hist_dt,
                    force, torque, wall_force, update_history,
                    rec_first, rec_second, rec_force, rec_point, rec_xi, far_j, far_f):
    """:func:`forces_frictional` over the rows ``i0 <= i < i1`` of the neighbour list (their
    pairs and their wall contacts) only. A row adds to its particle i and to partners
    j > i, never to a particle before ``i0``. The reactions on partners past the rows
    (``j >= i1``) are not added but listed, in row order, in ``far_j`` (their particle) and
    ``far_f`` (``-F`` and the torque on j, 6 columns) for the caller to add: a block of rows
    then writes only its own particles. Returns ``(n_recorded, max_overlap_ratio,
    particle_of_max, n_far)``.

    Written for the cost per pair with every floating-point operation as the law states it
    (the results are those of the plain loop bit for bit): particle i's state is read once
    per row and its force and torque summed in registers, in the same order as into the
    arrays (no partner of the row is i itself); the partner and list indices are unsigned
    and the rows start at 0 or later, so no index needs a negative-index correction (the
    list index unsigned too: 1-2 %); no division checks for zero (``error_model="numpy"``: a
    zero distance gives non-finite forces, which the guard reports); the largest overlap
    ratio is only divided out when it may be a new maximum (``h > worst min(R_i, R_j)``,
    with a margin far above rounding, lets through every case where ``h / min(R_i, R_j) >
    worst``); a wall slot's history that is already zero is not written again (most stay
    zero), while a pair's is zeroed whenever apart (the lines of the list's history are
    written for its contacts anyway: testing first cost 3-4 % of a step)."""
    n_walls = w_offset.shape[0]
    far = pos.shape[0] >= MIN_PARTICLES      # the state outgrows the caches: prefetch
    record = rec_first.shape[0] > 0
    n_rec = 0
    n_far = 0
    worst = 0.0
    worst_p = -1
    for i in range(max(i0, 0), i1):
        if far:
            ahead = _prefetch_ahead(i, nl_start, nl_j, radius, mass, pos, vel, force)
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
        for kk in range(nl_start[i], nl_start[i + 1]):
            k = np.uint64(kk)
            jj = nl_j[k]
            j = np.uint64(jj)
            dx = pix - pos[j, 0]
            dy = piy - pos[j, 1]
            dz = piz - pos[j, 2]
            rj = radius[j]
            rsum = ri + rj
            d2 = dx * dx + dy * dy + dz * dz
            if d2 >= rsum * rsum:
                if update_history:
                    xi_pair[k, 0] = 0.0
                    xi_pair[k, 1] = 0.0
                    xi_pair[k, 2] = 0.0
                continue
            d = np.sqrt(d2)
            h = rsum - d
            nx = dx / d
            ny = dy / d
            nz = dz / d
            mj = mass[j]
            r_ij = ri * rj / rsum
            m_ij = mi * mj / (mi + mj)
            li = -(ri - 0.5 * h)       # lever of i along n
            lj = rj - 0.5 * h          # lever of j along n
            # contact velocities v + w x d_c, with d_c = l n
            vix = uix + li * (oiy * nz - oiz * ny)
            viy = uiy + li * (oiz * nx - oix * nz)
            viz = uiz + li * (oix * ny - oiy * nx)
            vjx = vel[j, 0] + lj * (omega[j, 1] * nz - omega[j, 2] * ny)
            vjy = vel[j, 1] + lj * (omega[j, 2] * nx - omega[j, 0] * nz)
            vjz = vel[j, 2] + lj * (omega[j, 0] * ny - omega[j, 1] * nx)
            vx = vix - vjx
            vy = viy - vjy
            vz = viz - vjz
            vn = vx * nx + vy * ny + vz * nz
            fn = normal_elastic(kn_coef, hertz, r_ij, h) - gamma_n * m_ij * vn
            ftx, fty, ftz, x0, x1, x2 = _tangential(
                kt_coef, gamma_t, mu, r_ij, m_ij, h, fn, nx, ny, nz,
                vx - vn * nx, vy - vn * ny, vz - vn * nz,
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
            if jj < i1:
                force[j, 0] -= fx
                force[j, 1] -= fy
                force[j, 2] -= fz
                torque[j, 0] -= lj * cx
                torque[j, 1] -= lj * cy
                torque[j, 2] -= lj * cz
            else:
                far_j[n_far] = jj
                far_f[n_far, 0] = fx
                far_f[n_far, 1] = fy
                far_f[n_far, 2] = fz
                far_f[n_far, 3] = lj * cx
                far_f[n_far, 4] = lj * cy
                far_f[n_far, 5] = lj * cz
                n_far += 1
            worst, worst_p = _worst_overlap(h, min(ri, rj), i, worst, worst_p)
            if record:
                rec_first[n_rec] = i
                rec_second[n_rec] = nl_j[k]
                rec_force[n_rec, 0] = fx
                rec_force[n_rec, 1] = fy
                rec_force[n_rec, 2] = fz
                rec_point[n_rec, 0] = pix + li * nx
                rec_point[n_rec, 1] = piy + li * ny
                rec_point[n_rec, 2] = piz + li * nz
                rec_xi[n_rec, 0] = x0
                rec_xi[n_rec, 1] = x1
                rec_xi[n_rec, 2] = x2
                n_rec += 1
        near = w_mask[i]            # the walls close enough to touch before the next rebuild
        for w in range(n_walls if near != 0 else 0):
            if near & (1 << w) == 0:
                continue
            nx = w_normal[w, 0]
            ny = w_normal[w, 1]
            nz = w_normal[w, 2]
            dist = pix * nx + piy * ny + piz * nz - w_offset[w]
            h = ri - dist
            if h <= 0.0:
                if update_history and _not_zero(xi_wall[i, w, 0], xi_wall[i, w, 1],
                                                xi_wall[i, w, 2]):
                    xi_wall[i, w, 0] = 0.0
                    xi_wall[i, w, 1] = 0.0
                    xi_wall[i, w, 2] = 0.0
                continue
            li = -dist                 # lever to the wall plane along n
            vx = uix + li * (oiy * nz - oiz * ny) - w_vel[w, 0]
            vy = uiy + li * (oiz * nx - oix * nz) - w_vel[w, 1]
            vz = uiz + li * (oix * ny - oiy * nx) - w_vel[w, 2]
            vn = vx * nx + vy * ny + vz * nz
            fn = normal_elastic(kn_coef, hertz, ri, h) - gamma_n * mi * vn
            ftx, fty, ftz, x0, x1, x2 = _tangential(
                kt_coef, gamma_t, mu, ri, mi, h, fn, nx, ny, nz,
                vx - vn * nx, vy - vn * ny, vz - vn * nz,
                xi_wall[i, w, 0], xi_wall[i, w, 1], xi_wall[i, w, 2], hist_dt)
            if update_history:
                xi_wall[i, w, 0] = x0
                xi_wall[i, w, 1] = x1
                xi_wall[i, w, 2] = x2
            fx = fn * nx + ftx
            fy = fn * ny + fty
            fz = fn * nz + ftz
            fix += fx
            fiy += fy
            fiz += fz
            wall_force[w, 0] -= fx
            wall_force[w, 1] -= fy
            wall_force[w, 2] -= fz
            tix += li * (ny * ftz - nz * fty)
            tiy += li * (nz * ftx - nx * ftz)
            tiz += li * (nx * fty - ny * ftx)
            ratio = h / ri
            if ratio > worst:
                worst = ratio
                worst_p = i
            if record:
                rec_first[n_rec] = i
                rec_second[n_rec] = -1 - w
                rec_force[n_rec, 0] = fx
                rec_force[n_rec, 1] = fy
                rec_force[n_rec, 2] = fz
                rec_point[n_rec, 0] = pix + li * nx
                rec_point[n_rec, 1] = piy + li * ny
                rec_point[n_rec, 2] = piz + li * nz
                rec_xi[n_rec, 0] = x0
                rec_xi[n_rec, 1] = x1
                rec_xi[n_rec, 2] = x2
                n_rec += 1
        force[i, 0] = fix
        force[i, 1] = fiy
        force[i, 2] = fiz
        torque[i, 0] = tix
        torque[i, 1] = tiy
        torque[i, 2] = tiz
    return n_rec, worst, worst_p, n_far


@njit(cache=True, fastmath=FMA)
def forces_frictionless(pos, vel, radius, mass, nl_start, nl_j,
                        w_normal, w_offset, w_vel,
                        kn_coef, hertz, gamma_n, force, wall_force,
                        rec_first, rec_second, rec_force, rec_point):
    """Accumulate the normal contact forces (N) of a frictionless scene (mu = 0).

    The law of :func:`forces_frictional` without tangential force, history, rotation or
    torque; same arguments and records where they apply. Returns
    ``(n_recorded, max_overlap_ratio, particle_of_max)``.
    """
    r = frictionless_rows(0, pos.shape[0], pos, vel, radius, mass, nl_start, nl_j,
                          w_normal, w_offset, w_vel, kn_coef, hertz, gamma_n, force,
                          wall_force, rec_first, rec_second, rec_force, rec_point,
                          np.zeros(0, dtype=np.int64), np.zeros((0, 6)))
    return r[0], r[1], r[2]


@njit(cache=True, fastmath=FMA, error_model="numpy")
def frictionless_rows(i0, i1, pos, vel, radius, mass, nl_start, nl_j,
                      w_normal, w_offset, w_vel, kn_coef, hertz, gamma_n, force, wall_force,
                      rec_first, rec_second, rec_force, rec_point, far_j, far_f):
    """:func:`forces_frictionless` over the rows ``i0 <= i < i1`` only (as, and written as,
    :func:`frictional_rows`; ``far_f`` columns 3-5 unused)."""
    n_walls = w_offset.shape[0]
    far = pos.shape[0] >= MIN_PARTICLES      # the state outgrows the caches: prefetch
    record = rec_first.shape[0] > 0
    n_rec = 0
    n_far = 0
    worst = 0.0
    worst_p = -1
    for i in range(max(i0, 0), i1):
        if far:
            _prefetch_ahead(i, nl_start, nl_j, radius, mass, pos, vel, force)
        ri = radius[i]
        mi = mass[i]
        pix, piy, piz = pos[i, 0], pos[i, 1], pos[i, 2]
        uix, uiy, uiz = vel[i, 0], vel[i, 1], vel[i, 2]
        fix, fiy, fiz = force[i, 0], force[i, 1], force[i, 2]
        for kk in range(nl_start[i], nl_start[i + 1]):
            k = np.uint64(kk)
            jj = nl_j[k]
            j = np.uint64(jj)
            dx = pix - pos[j, 0]
            dy = piy - pos[j, 1]
            dz = piz - pos[j, 2]
            rj = radius[j]
            rsum = ri + rj
            d2 = dx * dx + dy * dy + dz * dz
            if d2 >= rsum * rsum:
                continue
            d = np.sqrt(d2)
            h = rsum - d
            nx = dx / d
            ny = dy / d
            nz = dz / d
            mj = mass[j]
            r_ij = ri * rj / rsum
            m_ij = mi * mj / (mi + mj)
            vn = ((uix - vel[j, 0]) * nx + (uiy - vel[j, 1]) * ny + (uiz - vel[j, 2]) * nz)
            fn = normal_elastic(kn_coef, hertz, r_ij, h) - gamma_n * m_ij * vn
            fx = fn * nx
            fy = fn * ny
            fz = fn * nz
            fix += fx
            fiy += fy
            fiz += fz
            if jj < i1:
                force[j, 0] -= fx
                force[j, 1] -= fy
                force[j, 2] -= fz
            else:
                far_j[n_far] = jj
                far_f[n_far, 0] = fx
                far_f[n_far, 1] = fy
                far_f[n_far, 2] = fz
                n_far += 1
            worst, worst_p = _worst_overlap(h, min(ri, rj), i, worst, worst_p)
            if record:
                li = -(ri - 0.5 * h)
                rec_first[n_rec] = i
                rec_second[n_rec] = nl_j[k]
                rec_force[n_rec, 0] = fx
                rec_force[n_rec, 1] = fy
                rec_force[n_rec, 2] = fz
                rec_point[n_rec, 0] = pix + li * nx
                rec_point[n_rec, 1] = piy + li * ny
                rec_point[n_rec, 2] = piz + li * nz
                n_rec += 1
        for w in range(n_walls):    # every wall: cheaper here than the wall mask (measured)
            nx = w_normal[w, 0]
            ny = w_normal[w, 1]
            nz = w_normal[w, 2]
            dist = pix * nx + piy * ny + piz * nz - w_offset[w]
            h = ri - dist
            if h <= 0.0:
                continue
            vn = ((uix - w_vel[w, 0]) * nx + (uiy - w_vel[w, 1]) * ny
                  + (uiz - w_vel[w, 2]) * nz)
            fn = normal_elastic(kn_coef, hertz, ri, h) - gamma_n * mi * vn
            fx = fn * nx
            fy = fn * ny
            fz = fn * nz
            fix += fx
            fiy += fy
            fiz += fz
            wall_force[w, 0] -= fx
            wall_force[w, 1] -= fy
            wall_force[w, 2] -= fz
            ratio = h / ri
            if ratio > worst:
                worst = ratio
                worst_p = i
            if record:
                rec_first[n_rec] = i
                rec_second[n_rec] = -1 - w
                rec_force[n_rec, 0] = fx
                rec_force[n_rec, 1] = fy
                rec_force[n_rec, 2] = fz
                rec_point[n_rec, 0] = pix - dist * nx
                rec_point[n_rec, 1] = piy - dist * ny
                rec_point[n_rec, 2] = piz - dist * nz
                n_rec += 1
        force[i, 0] = fix
        force[i, 1] = fiy
        force[i, 2] = fiz
    return n_rec, worst, worst_p, n_far


@njit(cache=True, fastmath=FMA)
def far_capacity(nl_start, nl_j, blocks):
    """The most pairs of one row block whose partner lies past the block (``j >=`` its end):
    the room :func:`forces_blocks` needs per block in ``far_j``, ``far_f``."""
    most = 0
    for b in range(blocks.shape[0] - 1):
        m = 0
        for k in range(nl_start[blocks[b]], nl_start[blocks[b + 1]]):
            if nl_j[k] >= blocks[b + 1]:
                m += 1
        most = max(most, m)
    return most


@njit(cache=True, fastmath=FMA, parallel=True)
def forces_blocks(frictional, blocks, pos, vel, omega, radius, mass, nl_start, nl_j, xi_pair,
                  w_normal, w_offset, w_vel, w_mask, xi_wall,
                  kn_coef, kt_coef, hertz, gamma_n, gamma_t, mu, hist_dt, update_history,
                  force, torque, wall_force, acc_wall, far_j, far_f, n_far, worst, worst_p):
    """Reset and fill ``force``, ``torque`` (N, 3) and ``wall_force`` (W, 3) with the contact
    forces, the row blocks ``blocks[b]:blocks[b+1]`` in parallel.

    Race-free scatter: a row adds its pair's force to i and its reaction to j > i. Each
    block first zeroes and then fills its own particles only (its rows and their partners
    inside the block); the reactions on particles past the block go to the block's own list
    ``far_j[b]``, ``far_f[b]`` (``n_far[b]`` of them, room from :func:`far_capacity`) and its
    wall forces to ``acc_wall[b]`` (B, W, 3). Then, serially and in block order, the lists
    are subtracted from their particles and the wall forces summed. So every sum is taken in
    an order fixed by the list and the blocks: the same bits on every run with the same
    blocks, the serial sums up to their order. ``acc_torque`` is not needed when
    frictionless (``torque`` is left as it is). Each block's largest overlap ratio and its
    particle go to ``worst[b]``, ``worst_p[b]``. The history is advanced as in the serial
    kernels (each pair and wall contact belongs to one row, so to one block). Returns
    ``(max_overlap_ratio, particle)`` as the serial kernels do.
    """
    nb = blocks.shape[0] - 1
    no_int = np.zeros(0, dtype=np.int64)    # no contact records in parallel
    no_vec = np.zeros((0, 3))
    for b in prange(nb):
        i0 = blocks[b]
        i1 = blocks[b + 1]
        for i in range(i0, i1):
            for d in range(3):
                force[i, d] = 0.0
        if frictional:
            for i in range(i0, i1):
                for d in range(3):
                    torque[i, d] = 0.0
        wf = acc_wall[b]
        for w in range(wf.shape[0]):
            for d in range(3):
                wf[w, d] = 0.0
        if frictional:
            r = frictional_rows(i0, i1, pos, vel, omega, radius, mass, nl_start,
                                nl_j, xi_pair, w_normal, w_offset, w_vel, w_mask, xi_wall,
                                kn_coef, kt_coef, hertz, gamma_n, gamma_t, mu, hist_dt,
                                force, torque, wf, update_history, no_int, no_int, no_vec,
                                no_vec, no_vec, far_j[b], far_f[b])
        else:
            r = frictionless_rows(i0, i1, pos, vel, radius, mass, nl_start, nl_j,
                                  w_normal, w_offset, w_vel, kn_coef, hertz, gamma_n, force,
                                  wf, no_int, no_int, no_vec, no_vec, far_j[b], far_f[b])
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
    for w in range(wall_force.shape[0]):
        for d in range(3):
            s = acc_wall[0, w, d]
            for b in range(1, nb):
                s += acc_wall[b, w, d]
            wall_force[w, d] = s
    best = 0.0
    best_p = -1
    for b in range(nb):        # the serial rule: the first strictly larger ratio wins
        if worst[b] > best:
            best = worst[b]
            best_p = worst_p[b]
    return best, best_p
