"""Time integration of Eqs. 3-4: 5th-order Gear predictor-corrector and velocity Verlet.

Units: SI. State arrays are unscaled derivatives, shape (N, 3): position x (m), velocity v,
acceleration a, and for Gear d3, d4, d5 (the 3rd to 5th time derivatives); rotation keeps the
angular velocity w (rad/s), angular acceleration and, for Gear, its 2nd-4th derivatives.
Orientation is not integrated: a sphere's forces do not depend on it.

Gear-5 (REFERENCE.md; Allen & Tildesley App. E): Taylor predictor, forces at the predicted
positions *and velocities*, then with ``Da = a(forces) - a(pred)`` the scaled corrector
``y_k += c_k dt^2/2 Da``, ``c = (3/16, 251/360, 1, 11/18, 1/6, 1/60)``, written here on the
unscaled derivatives. The rotation runs the same scheme one order down (w is the first
derivative of the rotation vector).

Velocity Verlet: ``v += a dt/2; x += v dt``; forces at the new positions with the half-step
velocities (the usual choice for velocity-dependent DEM forces, as in LIGGGHTS); ``v += a dt/2``.

:func:`advance` runs many steps in one compiled loop and returns early when the neighbour
list must be rebuilt or the guard trips; the Python side (:mod:`granular.simulate`) does the
rebuild, sampling and bookkeeping between calls.
"""

import numpy as np
from numba import njit, prange

from .contact import (FMA, far_capacity, forces_blocks, forces_frictional,
                      forces_frictionless)
from .neighbours import (adaptive_skin, build, build_blocks, carry_history,
                         carry_history_blocks, past_half_skin, wall_mask, walls_moved)
from .parallel import row_blocks
from .timestep import GEAR5_CORRECTOR

GEAR5, VERLET = 0, 1
SCHEMES = {"gear5": GEAR5, "verlet": VERLET}

# advance() status codes
DONE, REBUILD, OVERLAP, NONFINITE = 0, 1, 2, 3

_C0, _C1, _C2, _C3, _C4, _C5 = GEAR5_CORRECTOR

FLUSH = 1e-200
"""Gear-5's 3rd-5th derivatives (translation and rotation, SI units) smaller than this are set
to zero by the corrector. Out of contact they decay step by step without reaching zero, into
subnormal numbers, whose arithmetic the CPU runs in microcode at some hundred cycles an
operation: in the paper's settling, thousands of them made the steps of the falling phase
(t = 0.3-0.9 s) cost 1.4-2.0 ms against 0.26 ms for a settled step. A term that small adds
less than 1e-210 to anything it feeds, far below the rounding of a normal value (and
``dt^5/120`` times it stays a normal number, so the predictor makes no subnormals either)."""


@njit(cache=True, fastmath=FMA)
def _gear_predict(x, v, a, d3, d4, d5, dt):
    h2 = dt * dt / 2.0
    h3 = h2 * dt / 3.0
    h4 = h3 * dt / 4.0
    h5 = h4 * dt / 5.0
    for k in range(v.shape[0]):
        x[k] += dt * v[k] + h2 * a[k] + h3 * d3[k] + h4 * d4[k] + h5 * d5[k]
        v[k] += dt * a[k] + h2 * d3[k] + h3 * d4[k] + h4 * d5[k]
        a[k] += dt * d3[k] + h2 * d4[k] + h3 * d5[k]
        d3[k] += dt * d4[k] + h2 * d5[k]
        d4[k] += dt * d5[k]


@njit(cache=True, fastmath=FMA)
def _gear_predict_rot(w, al, o3, o4, o5, dt):
    h2 = dt * dt / 2.0
    h3 = h2 * dt / 3.0
    h4 = h3 * dt / 4.0
    for k in range(w.shape[0]):
        w[k] += dt * al[k] + h2 * o3[k] + h3 * o4[k] + h4 * o5[k]
        al[k] += dt * o3[k] + h2 * o4[k] + h3 * o5[k]
        o3[k] += dt * o4[k] + h2 * o5[k]
        o4[k] += dt * o5[k]


@njit(cache=True, fastmath=FMA)
def _half_kick(v, a, dt):
    h = 0.5 * dt
    for k in range(v.shape[0]):
        v[k] += h * a[k]


@njit(cache=True, fastmath=FMA)
def _drift(x, v, dt):
    for k in range(x.shape[0]):
        x[k] += dt * v[k]


@njit(cache=True, fastmath=FMA)
def _flat(a, i0, i1):
    """Components ``3 i0 ... 3 i1`` of a contiguous (N, 3) array, as a flat view: loops from
    0 over a view (not from ``3 i0`` over the whole) vectorise."""
    return a.reshape(-1)[3 * i0:3 * i1]


@njit(cache=True, fastmath=FMA)
def _predict_rows(i0, i1, scheme, frictional, dt, pos, vel, acc, d3, d4, d5,
                  omega, alpha, o3, o4, o5):
    """The first half of a step for particles ``i0 <= i < i1``: Gear-5's Taylor predictor
    (translation, and rotation one order down when frictional), or Verlet's first kick and
    drift (and the rotation's kick). Flat loops over the components."""
    x, v, a = _flat(pos, i0, i1), _flat(vel, i0, i1), _flat(acc, i0, i1)
    if scheme == GEAR5:
        _gear_predict(x, v, a, _flat(d3, i0, i1), _flat(d4, i0, i1), _flat(d5, i0, i1), dt)
        if frictional:
            _gear_predict_rot(_flat(omega, i0, i1), _flat(alpha, i0, i1), _flat(o3, i0, i1),
                              _flat(o4, i0, i1), _flat(o5, i0, i1), dt)
    else:
        _half_kick(v, a, dt)
        _drift(x, v, dt)
        if frictional:
            _half_kick(_flat(omega, i0, i1), _flat(alpha, i0, i1), dt)


@njit(cache=True, fastmath=FMA, inline="always")
def _flushed(x):
    """``x``, or zero when ``|x| <`` :data:`FLUSH` (a NaN stays NaN, for the guard)."""
    return 0.0 if abs(x) < FLUSH else x


@njit(cache=True, fastmath=FMA)
def _gear_correct(x, v, a, d3, d4, d5, da, cx, cv, c3, c4, c5):
    """Gear-5 corrector over flat (contiguous) components, given ``da = a(forces) - a(pred)``
    of each: ``x`` (may be empty: the rotation, with w for v) moves by ``cx da``, v by ``cv da``,
    a by ``da``, the 3rd-5th derivatives by ``c3 da`` ... ``c5 da`` (then flushed, :data:`FLUSH`).
    Flat loops, which LLVM vectorises; with :func:`_acceleration_change` 0.76x the time of one
    (N, 3) loop doing both (13.6 against 17.9 us for the paper scene's translation), the same
    bits."""
    for k in range(x.shape[0]):
        x[k] += cx * da[k]
    for k in range(v.shape[0]):
        v[k] += cv * da[k]
        a[k] += da[k]
        d3[k] = _flushed(d3[k] + c3 * da[k])
        d4[k] = _flushed(d4[k] + c4 * da[k])
        d5[k] = _flushed(d5[k] + c5 * da[k])


@njit(cache=True, fastmath=FMA)
def _acceleration_change(da, a, force, inv_mass, gravity):
    """``da = F/m + g - a`` (N, 3): the new accelerations (or ``T/I`` with zero gravity) less
    the predicted ones, into ``da``."""
    for i in range(a.shape[0]):
        for d in range(3):
            da[i, d] = force[i, d] * inv_mass[i] + gravity[d] - a[i, d]


@njit(cache=True, fastmath=FMA)
def _kick_with(v, a, force, inv_mass, gravity, dt):
    """Verlet's second half: ``a = F/m + g`` and ``v += a dt/2``."""
    h = 0.5 * dt
    for i in range(v.shape[0]):
        for d in range(3):
            a[i, d] = force[i, d] * inv_mass[i] + gravity[d]
            v[i, d] += h * a[i, d]


@njit(cache=True, fastmath=FMA)
def _energy_and_rebuild(e, pos, vel, omega, mass, inertia, nl_ref, dt, skin):
    """``e`` plus twice the kinetic energy, summed on in particle order as :func:`_energy`
    does, and whether a particle may pass half the skin within the
    next step (:func:`granular.neighbours.needs_rebuild`), in one pass."""
    half = 0.5 * skin
    rebuild = False
    for i in range(vel.shape[0]):
        e += mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        e += inertia[i] * (omega[i, 0] ** 2 + omega[i, 1] ** 2 + omega[i, 2] ** 2)
        if not rebuild:
            rebuild = past_half_skin(pos[i, 0] - nl_ref[i, 0], pos[i, 1] - nl_ref[i, 1],
                                     pos[i, 2] - nl_ref[i, 2], vel[i, 0], vel[i, 1],
                                     vel[i, 2], dt, half)
    return e, rebuild


@njit(cache=True, fastmath=FMA)
def _energy(e, vel, omega, mass, inertia):
    """``e`` plus twice the kinetic energy (J), summed on in particle order (the sum
    :func:`kinetic_energy` halves)."""
    for i in range(vel.shape[0]):
        e += mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        e += inertia[i] * (omega[i, 0] ** 2 + omega[i, 1] ** 2 + omega[i, 2] ** 2)
    return e


@njit(cache=True, fastmath=FMA)
def _moved_past(pos, nl_ref, half):
    """Whether a particle is ``half`` (m) or more from where the list was built."""
    lim = half * half * (1.0 - 1e-9)     # a margin far above rounding: never late
    for i in range(pos.shape[0]):
        dx = pos[i, 0] - nl_ref[i, 0]
        dy = pos[i, 1] - nl_ref[i, 1]
        dz = pos[i, 2] - nl_ref[i, 2]
        if dx * dx + dy * dy + dz * dz >= lim:
            return True
    return False


CHUNK = 256
"""Particles per chunk of the fused second half-step: the corrector, the kinetic energy and
the next predictor of 256 particles (about 70 kB of state) run one after the other while the
chunk is in cache, so the state is streamed from memory once a step instead of twice."""


@njit(cache=True, fastmath=FMA)
def _finish_rows(i0, i1, scheme, frictional, predict, dt, pos, vel, acc, d3, d4, d5,
                 omega, alpha, o3, o4, o5, force, torque, inv_mass, inv_inertia, gravity,
                 mass, inertia, nl_ref, skin):
    """The second half of a step for particles ``i0 <= i < i1``, with the per-step checks,
    chunk by chunk (:data:`CHUNK`): Gear-5's corrector with the new accelerations
    ``F/m + g`` (and ``T/I``), or Verlet's new accelerations and second kick; their part of
    the kinetic energy; then, with ``predict``, already the first half of the next step
    (:func:`_predict_rows`) and the rebuild test on those predicted positions (the list
    must hold at the next force evaluation: a particle half the skin from where the list
    was built); else the rebuild test of the corrected state with its look-ahead
    (:func:`granular.neighbours.needs_rebuild`). Returns ``(e, rebuild)``, ``e`` twice
    their kinetic energy (J), summed in particle order."""
    no_gravity = np.zeros(3)
    scratch = np.empty((CHUNK if scheme == GEAR5 else 0, 3))   # the corrector's da
    cx = _C0 * dt * dt / 2.0      # Gear-5's corrector on unscaled derivatives
    cv = _C1 * dt / 2.0
    c3 = 3.0 * _C3 / dt
    c4 = 12.0 * _C4 / (dt * dt)
    c5 = 60.0 * _C5 / (dt * dt * dt)
    half = 0.5 * skin
    e = 0.0
    rebuild = False
    for c0 in range(i0, i1, CHUNK):
        c1 = min(c0 + CHUNK, i1)
        r = slice(c0, c1)
        if scheme == GEAR5:
            da = scratch[:c1 - c0]
            flat_da = scratch.reshape(-1)[:3 * (c1 - c0)]
            _acceleration_change(da, acc[r], force[r], inv_mass[r], gravity)
            _gear_correct(_flat(pos, c0, c1), _flat(vel, c0, c1), _flat(acc, c0, c1),
                          _flat(d3, c0, c1), _flat(d4, c0, c1), _flat(d5, c0, c1), flat_da,
                          cx, cv, c3, c4, c5)
            if frictional:
                _acceleration_change(da, alpha[r], torque[r], inv_inertia[r], no_gravity)
                _gear_correct(flat_da[:0], _flat(omega, c0, c1), _flat(alpha, c0, c1),
                              _flat(o3, c0, c1), _flat(o4, c0, c1), _flat(o5, c0, c1),
                              flat_da, cx, cv, c3, c4, c5)
        else:
            _kick_with(vel[r], acc[r], force[r], inv_mass[r], gravity, dt)
            if frictional:
                _kick_with(omega[r], alpha[r], torque[r], inv_inertia[r], no_gravity, dt)
        if predict:
            e = _energy(e, vel[r], omega[r], mass[r], inertia[r])
            _predict_rows(c0, c1, scheme, frictional, dt, pos, vel, acc, d3, d4, d5,
                          omega, alpha, o3, o4, o5)
            if not rebuild:
                rebuild = _moved_past(pos[r], nl_ref[r], half)
        else:
            e, moved = _energy_and_rebuild(e, pos[r], vel[r], omega[r], mass[r], inertia[r],
                                           nl_ref[r], dt, skin)
            rebuild = rebuild or moved
    return e, rebuild


@njit(cache=True, fastmath=FMA, parallel=True)
def _predict_blocks(parts, scheme, frictional, dt, pos, vel, acc, d3, d4, d5,
                    omega, alpha, o3, o4, o5):
    """:func:`_predict_rows` over the particle blocks ``parts``, in parallel."""
    for b in prange(parts.shape[0] - 1):
        _predict_rows(parts[b], parts[b + 1], scheme, frictional, dt, pos, vel, acc,
                      d3, d4, d5, omega, alpha, o3, o4, o5)


@njit(cache=True, fastmath=FMA, parallel=True)
def _finish_blocks(parts, scheme, frictional, predict, dt,
                   pos, vel, acc, d3, d4, d5, omega, alpha, o3, o4, o5, force, torque,
                   inv_mass, inv_inertia, gravity, mass, inertia, nl_ref, skin, e_b, rebuild_b):
    """:func:`_finish_rows` over the particle blocks ``parts``, in parallel. Returns
    ``(kinetic_energy, rebuild)``, the blocks' energies added in block order."""
    nb = parts.shape[0] - 1
    for b in prange(nb):
        r = _finish_rows(parts[b], parts[b + 1], scheme, frictional, predict, dt, pos, vel,
                         acc, d3, d4, d5, omega, alpha, o3, o4, o5, force, torque, inv_mass,
                         inv_inertia, gravity, mass, inertia, nl_ref, skin)
        e_b[b] = r[0]
        rebuild_b[b] = r[1]
    e = 0.0
    rebuild = False
    for b in range(nb):
        e += e_b[b]
        rebuild = rebuild or rebuild_b[b]
    return 0.5 * e, rebuild


@njit(cache=True, fastmath=FMA)
def rebuild_list(pos, radius, skin, frictional, nl_start, nl_j, xi_pair, nl_ref, n_threads=1):
    """A new Verlet list at ``pos`` with the tangential history carried over (the Python
    side's ``Engine._rebuild``): ``(nl_start, nl_j, xi_pair)``; the reference positions
    ``nl_ref`` are set to ``pos`` in place (a new array would be one more while the old list
    is still held). ``n_threads`` above 1 searches the rows and carries the history in that
    many blocks in parallel: the same list and history."""
    if n_threads > 1:
        start, nbr = build_blocks(pos, radius, skin, nl_start, n_threads)
        if frictional:
            xi_pair = carry_history_blocks(nl_start, nl_j, xi_pair, start, nbr, n_threads)
    else:
        start, nbr = build(pos, radius, skin, nl_j.shape[0] + nl_j.shape[0] // 8 + 64)
        if frictional:
            xi_pair = carry_history(nl_start, nl_j, xi_pair, start, nbr)
    nl_ref[:] = pos
    return start, nbr, xi_pair


@njit(cache=True, fastmath=FMA)
def kinetic_energy(vel, omega, mass, inertia):
    """Translational plus rotational kinetic energy (J)."""
    return 0.5 * _energy(0.0, vel, omega, mass, inertia)


@njit(cache=True, fastmath=FMA, inline="always")
def _normal_energy(kn_coef, hertz, r_ij, h):
    """Energy (J) of the normal spring at overlap ``h``: (2/5) or (1/2) kn_coef R^(2-a) h^(1+a)."""
    if hertz:
        return 0.4 * kn_coef * np.sqrt(r_ij * h) * h * h
    return 0.5 * kn_coef * r_ij * h * h


@njit(cache=True, fastmath=FMA, inline="always")
def _tangential_energy(kt_coef, r_ij, h, x0, x1, x2):
    """Energy (J) of the tangential spring k_t = kt_coef sqrt(R h) stretched by xi."""
    return 0.5 * kt_coef * np.sqrt(r_ij * h) * (x0 ** 2 + x1 ** 2 + x2 ** 2)


@njit(cache=True, fastmath=FMA)
def elastic_energy(frictional, pos, radius, nl_start, nl_j, xi_pair, w_normal, w_offset,
                   xi_wall, kn_coef, kt_coef, hertz):
    """Elastic energy (J) stored in the contacts of the current state, for the energy guard.

    Normal: the work of ``F_n^e`` from contact onset, ``kn_coef R_ij^(2-alpha) h^(alpha+1)/
    (alpha+1)``; tangential (frictional scenes): ``k_t |xi|^2/2`` with ``k_t = kt_coef
    sqrt(R_ij h)`` at the current overlap (exact for a fixed overlap; the spring's stiffness
    follows h, so this part is an estimate). Walls as in :mod:`granular.contact`.
    """
    e = 0.0
    n = pos.shape[0]
    for i in range(n):
        ri = radius[i]
        for k in range(nl_start[i], nl_start[i + 1]):
            j = nl_j[k]
            rsum = ri + radius[j]
            d2 = ((pos[i, 0] - pos[j, 0]) ** 2 + (pos[i, 1] - pos[j, 1]) ** 2
                  + (pos[i, 2] - pos[j, 2]) ** 2)
            if d2 >= rsum * rsum:
                continue
            h = rsum - np.sqrt(d2)
            r_ij = ri * radius[j] / rsum
            e += _normal_energy(kn_coef, hertz, r_ij, h)
            if frictional:   # (a frictionless run has no history to index)
                e += _tangential_energy(kt_coef, r_ij, h, xi_pair[k, 0], xi_pair[k, 1],
                                        xi_pair[k, 2])
        for w in range(w_offset.shape[0]):
            h = ri - (pos[i, 0] * w_normal[w, 0] + pos[i, 1] * w_normal[w, 1]
                      + pos[i, 2] * w_normal[w, 2] - w_offset[w])
            if h <= 0.0:
                continue
            e += _normal_energy(kn_coef, hertz, ri, h)
            if frictional:
                e += _tangential_energy(kt_coef, ri, h, xi_wall[i, w, 0], xi_wall[i, w, 1],
                                        xi_wall[i, w, 2])
    return e


@njit(cache=True, fastmath=FMA)
def evaluate(frictional, pos, vel, omega, radius, mass, nl_start, nl_j, xi_pair,
             w_normal, w_offset, w_vel, w_mask, xi_wall,
             kn_coef, kt_coef, hertz, gamma_n, gamma_t, mu, hist_dt, update_history,
             force, torque, wall_force,
             rec_first, rec_second, rec_force, rec_point, rec_xi):
    """Reset and fill ``force``, ``torque``, ``wall_force`` at the given state.

    Returns ``(n_recorded, max_overlap_ratio, particle_of_max)`` as the contact kernels do.
    """
    force[:] = 0.0
    torque[:] = 0.0
    wall_force[:] = 0.0
    if frictional:
        return forces_frictional(pos, vel, omega, radius, mass, nl_start, nl_j, xi_pair,
                                 w_normal, w_offset, w_vel, w_mask, xi_wall,
                                 kn_coef, kt_coef, hertz, gamma_n, gamma_t, mu, hist_dt,
                                 force, torque, wall_force, update_history,
                                 rec_first, rec_second, rec_force, rec_point, rec_xi)
    return forces_frictionless(pos, vel, radius, mass, nl_start, nl_j,
                               w_normal, w_offset, w_vel, kn_coef, hertz, gamma_n,
                               force, wall_force, rec_first, rec_second, rec_force, rec_point)


@njit(cache=True, fastmath=FMA)
def advance(n_steps, scheme, frictional, dt, step0,
            pos, vel, acc, d3, d4, d5, omega, alpha, o3, o4, o5,
            radius, mass, inv_mass, inertia, inv_inertia, gravity,
            nl_start, nl_j, xi_pair, nl_ref, skin, skin_min, skin_max,
            w_normal, w_offset0, w_speed, w_vel, w_offset, w_mask, w_ref, xi_wall, wall_force,
            kn_coef, kt_coef, hertz, gamma_n, gamma_t, mu, max_overlap,
            force, torque, wall_work, n_threads=1):
    """Advance up to ``n_steps`` steps of ``dt`` (s) in place.

    Wall ``w`` sits at ``w_offset0[w] + w_speed[w] * t`` with ``t = (step0 + k) dt`` the
    stage time, so a resumed run puts walls exactly where an uninterrupted one does. Returns
    ``(steps_done, status, max_overlap_ratio, particle, kinetic_energy, nl_start, nl_j,
    xi_pair, nl_ref, rebuilds, skin)`` (the ratio is the largest over the steps done, or the
    offending step's for the guard); status is DONE, OVERLAP or NONFINITE (the guard: the
    state is that after the offending step; after NONFINITE the positions and velocities
    may already be predicted for the next one). ``wall_work[0]`` accumulates the work (J)
    the moving walls do on the particles, ``-dt sum_w wall_force_w . v_w`` each step.

    A step is: the first half-step (Gear-5 predictor, or Verlet's kick and drift), forces,
    then in one pass the second half-step, the kinetic energy, and already the next step's
    first half (:func:`_finish_rows`; not after the last step, nor after a guard stop, so
    the state returned is always a corrected one). The Verlet list is rebuilt here, when
    a particle has moved half the skin from where it was built (at the predicted positions
    of the next force evaluation, or, after the last step, the look-ahead test of the
    corrected state), or a wall half the skin from ``w_ref``, where it stood when the wall
    mask ``w_mask`` was made (:func:`granular.neighbours.wall_mask`; both are updated in
    place): the returned list, history and reference positions replace the engine's,
    ``rebuilds`` counts them. The call returns one step after a rebuild (fewer
    steps done than asked, status DONE), so that the caller drops the old list and history:
    the arrays it passed in stay alive until it returns, and a second rebuild in the same
    call would hold three lists at once. Where in a run the list is rebuilt does not change
    the results: the forces come from the pairs in contact, in row order, and every valid
    list holds all of them (and every valid wall mask all the wall contacts). So each new
    list takes its own skin (m), :func:`granular.neighbours.adaptive_skin` of the velocities
    between ``skin_min`` and ``skin_max``: ``skin`` is that of the list passed in, the one
    returned that of the list returned.

    ``n_threads`` 1 runs the serial kernels; more run the parallel ones on that many fixed
    blocks (:mod:`granular.parallel`), the same result up to the order of summation.
    """
    no_int = np.zeros(0, dtype=np.int64)   # no contact records while stepping
    no_vec = np.zeros((0, 3))
    n = pos.shape[0]
    n_walls = w_offset.shape[0]
    parallel = n_threads > 1
    # one block per thread, fixed by the list and the count: deterministic. The row blocks of
    # the forces are also the particle blocks of the integration, so a thread mostly works
    # on the same particles throughout a step.
    rows = row_blocks(nl_start, n_walls, n_threads)
    far = far_capacity(nl_start, nl_j, rows) if parallel else 0
    far_j = np.empty((n_threads, far), dtype=np.int64)
    far_f = np.empty((n_threads, far, 6))
    n_far = np.empty(n_threads, dtype=np.int64)
    acc_wall = np.empty((n_threads, n_walls, 3))
    worst_b = np.empty(n_threads)
    worst_pb = np.empty(n_threads, dtype=np.int64)
    e_b = np.empty(n_threads)
    rebuild_b = np.empty(n_threads, dtype=np.bool_)
    worst = 0.0
    worst_p = -1
    peak = 0.0        # largest overlap ratio over all steps of this call
    ke = 0.0
    rebuilds = 0
    predicted = False
    last = n_steps     # one step after a rebuild the call returns (see the docstring)
    for k in range(n_steps):
        if k >= last:
            break
        t_next = (step0 + k + 1) * dt
        for w in range(n_walls):
            w_offset[w] = w_offset0[w] + w_speed[w] * t_next
        if not predicted:
            if parallel:
                _predict_blocks(rows, scheme, frictional, dt, pos, vel, acc, d3, d4, d5,
                                omega, alpha, o3, o4, o5)
            else:
                _predict_rows(0, n, scheme, frictional, dt, pos, vel, acc, d3, d4, d5,
                              omega, alpha, o3, o4, o5)
        if parallel:
            worst, worst_p = forces_blocks(
                frictional, rows, pos, vel, omega, radius, mass, nl_start, nl_j, xi_pair,
                w_normal, w_offset, w_vel, w_mask, xi_wall,
                kn_coef, kt_coef, hertz, gamma_n, gamma_t, mu, dt, True,
                force, torque, wall_force, acc_wall, far_j, far_f, n_far, worst_b, worst_pb)
        else:
            _, worst, worst_p = evaluate(
                frictional, pos, vel, omega, radius, mass, nl_start, nl_j, xi_pair,
                w_normal, w_offset, w_vel, w_mask, xi_wall,
                kn_coef, kt_coef, hertz, gamma_n, gamma_t, mu, dt, True,
                force, torque, wall_force, no_int, no_int, no_vec, no_vec, no_vec)
        for w in range(n_walls):
            wall_work[0] -= dt * (wall_force[w, 0] * w_vel[w, 0] + wall_force[w, 1] * w_vel[w, 1]
                                  + wall_force[w, 2] * w_vel[w, 2])
        # corrector (or second kick), kinetic energy, next predictor and rebuild test in one pass
        predicted = k + 1 < last and not worst > max_overlap
        if parallel:
            ke, rebuild = _finish_blocks(
                rows, scheme, frictional, predicted, dt, pos, vel, acc,
                d3, d4, d5, omega, alpha, o3, o4, o5, force, torque, inv_mass, inv_inertia,
                gravity, mass, inertia, nl_ref, skin, e_b, rebuild_b)
        else:
            e, rebuild = _finish_rows(
                0, n, scheme, frictional, predicted, dt, pos, vel, acc, d3, d4, d5, omega,
                alpha, o3, o4, o5, force, torque, inv_mass, inv_inertia, gravity, mass,
                inertia, nl_ref, skin)
            ke = 0.5 * e
        peak = max(peak, worst)
        if not np.isfinite(ke):
            return (k + 1, NONFINITE, worst, worst_p, ke, nl_start, nl_j, xi_pair, nl_ref,
                    rebuilds, skin)
        if worst > max_overlap:
            return (k + 1, OVERLAP, worst, worst_p, ke, nl_start, nl_j, xi_pair, nl_ref,
                    rebuilds, skin)
        # a moving wall half the skin from where the wall mask was made, at the next force
        # evaluation: rebuild too (the mask holds while walls and particles each move less)
        t_after = (step0 + k + 2) * dt
        if not rebuild and n_walls > 0:
            rebuild = walls_moved(w_offset0, w_speed, t_after, w_ref, skin)
        if rebuild:
            skin = adaptive_skin(vel, dt, skin_min, skin_max)
            nl_start, nl_j, xi_pair = rebuild_list(pos, radius, skin, frictional,
                                                   nl_start, nl_j, xi_pair, nl_ref, n_threads)
            for w in range(n_walls):
                w_ref[w] = w_offset0[w] + w_speed[w] * t_after
            wall_mask(w_mask, nl_ref, radius, w_normal, w_ref, skin, xi_wall)
            rebuilds += 1
            last = min(last, k + 2)
            rows = row_blocks(nl_start, n_walls, n_threads)
            if parallel:
                far = far_capacity(nl_start, nl_j, rows)
                far_j = np.empty((n_threads, far), dtype=np.int64)
                far_f = np.empty((n_threads, far, 6))
    return last, DONE, peak, worst_p, ke, nl_start, nl_j, xi_pair, nl_ref, rebuilds, skin
