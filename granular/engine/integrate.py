"""Time integration of Eqs. 3-4: 5th-order Gear predictor-corrector and velocity Verlet.

Units: SI. The state is :class:`granular.engine.state.Particles`: unscaled derivatives,
shape (N, 3): position x (m), velocity v, acceleration a, and for Gear d3, d4, d5 (the 3rd to
5th time derivatives); rotation keeps the angular velocity w (rad/s), angular acceleration
and, for Gear, its 2nd-4th derivatives. Orientation is not integrated: a sphere's forces do
not depend on it.

Gear-5 (docs/formulas.md, "Gear-5"; Allen & Tildesley App. E): Taylor predictor, forces at
the predicted positions *and velocities*, then with ``Da = a(forces) - a(pred)`` the scaled
corrector ``y_k += c_k dt^2/2 Da``, ``c = (3/16, 251/360, 1, 11/18, 1/6, 1/60)``, written here
on the unscaled derivatives. The rotation runs the same scheme one order down (w is the first
derivative of the rotation vector).

Velocity Verlet: ``v += a dt/2; x += v dt``; forces at the new positions with the half-step
velocities (the usual choice for velocity-dependent DEM forces, as in LIGGGHTS); ``v += a dt/2``.

:func:`advance` runs many steps in one compiled loop and returns early after a list rebuild
or when the guard trips; the Python side (:mod:`granular.engine.engine`) does the sampling
and bookkeeping between calls. The forces are :mod:`granular.engine.contact`'s; the list's
rebuild and its tests are :mod:`granular.engine.neighbours`'.
"""

import numpy as np
from numba import njit, prange

from ..model.timestep import GEAR5_CORRECTOR
from .contact import FMA, forces, forces_blocks
from .neighbours import make_blocks, moved_half_skin, needs_rebuild, rebuild_list, walls_moved
from .state import Records
from .status import Status

GEAR5, VERLET = 0, 1
SCHEMES = {"gear5": GEAR5, "verlet": VERLET}

_DONE, _OVERLAP, _NONFINITE = int(Status.DONE), int(Status.OVERLAP), int(Status.NONFINITE)

_C0, _C1, _C2, _C3, _C4, _C5 = GEAR5_CORRECTOR

FLUSH = 1e-200
"""Gear-5's 3rd-5th derivatives (translation and rotation, SI units) smaller than this are set
to zero by the corrector. Out of contact they decay step by step without reaching zero, into
subnormal numbers, whose arithmetic the CPU runs in microcode at some hundred cycles an
operation (benchmarks/README.md, "Subnormal numbers"). A term that small adds less than
1e-210 to anything it feeds, far below the rounding of a normal value (and ``dt^5/120``
times it stays a normal number, so the predictor makes no subnormals either)."""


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
def _predict_rows(i0, i1, cfg, frictional, p):
    """The first half of a step for particles ``i0 <= i < i1``: Gear-5's Taylor predictor
    (translation, and rotation one order down when frictional), or Verlet's first kick and
    drift (and the rotation's kick). Flat loops over the components."""
    dt = cfg.dt
    x, v, a = _flat(p.pos, i0, i1), _flat(p.vel, i0, i1), _flat(p.acc, i0, i1)
    if cfg.scheme == GEAR5:
        _gear_predict(x, v, a, _flat(p.d3, i0, i1), _flat(p.d4, i0, i1), _flat(p.d5, i0, i1),
                      dt)
        if frictional:
            _gear_predict_rot(_flat(p.omega, i0, i1), _flat(p.alpha, i0, i1),
                              _flat(p.o3, i0, i1), _flat(p.o4, i0, i1), _flat(p.o5, i0, i1),
                              dt)
    else:
        _half_kick(v, a, dt)
        _drift(x, v, dt)
        if frictional:
            _half_kick(_flat(p.omega, i0, i1), _flat(p.alpha, i0, i1), dt)


@njit(cache=True, fastmath=FMA, inline="always")
def _flushed(x):
    """``x``, or zero when ``|x| <`` :data:`FLUSH` (a NaN stays NaN, for the guard)."""
    return 0.0 if abs(x) < FLUSH else x


@njit(cache=True, fastmath=FMA)
def _gear_correct(x, v, a, d3, d4, d5, da, cx, cv, c3, c4, c5):
    """Gear-5 corrector over flat (contiguous) components, given ``da = a(forces) - a(pred)``
    of each: ``x`` (may be empty: the rotation, with w for v) moves by ``cx da``, v by ``cv da``,
    a by ``da``, the 3rd-5th derivatives by ``c3 da`` ... ``c5 da`` (then flushed, :data:`FLUSH`).
    Flat loops, which LLVM vectorises (and so kept apart from :func:`_acceleration_change`)."""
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
def _energy(e, vel, omega, mass, inertia):
    """``e`` plus twice the kinetic energy (J), summed on in particle order (the sum
    :func:`kinetic_energy` halves)."""
    for i in range(vel.shape[0]):
        e += mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        e += inertia[i] * (omega[i, 0] ** 2 + omega[i, 1] ** 2 + omega[i, 2] ** 2)
    return e


CHUNK = 256
"""Particles per chunk of the fused second half-step: the corrector, the kinetic energy and
the next predictor of 256 particles (a few tens of kB of state) run one after the other while the
chunk is in cache, so the state is streamed from memory once a step instead of twice."""


@njit(cache=True, fastmath=FMA)
def _finish_rows(i0, i1, cfg, frictional, predict, p, nl):
    """The second half of a step for particles ``i0 <= i < i1``, with the per-step checks,
    chunk by chunk (:data:`CHUNK`): Gear-5's corrector with the new accelerations
    ``F/m + g`` (and ``T/I``), or Verlet's new accelerations and second kick; their part of
    the kinetic energy; then, with ``predict``, already the first half of the next step
    (:func:`_predict_rows`) and the rebuild test on those predicted positions (the list
    must hold at the next force evaluation: a particle half the skin from where the list
    was built, :func:`granular.engine.neighbours.moved_half_skin`); else the rebuild test of
    the corrected state with its look-ahead (:func:`granular.engine.neighbours.needs_rebuild`).
    Returns ``(e, rebuild)``, ``e`` twice
    their kinetic energy (J), summed in particle order."""
    # (the groups' fields bound once: see granular.engine.contact.frictional_rows)
    dt, gravity = cfg.dt, cfg.gravity
    gear = cfg.scheme == GEAR5
    pos, vel, acc, d3, d4, d5 = p.pos, p.vel, p.acc, p.d3, p.d4, p.d5
    omega, alpha, o3, o4, o5 = p.omega, p.alpha, p.o3, p.o4, p.o5
    force, torque, inv_mass, inv_inertia = p.force, p.torque, p.inv_mass, p.inv_inertia
    mass, inertia, nl_ref, skin = p.mass, p.inertia, nl.ref, nl.skin
    no_gravity = np.zeros(3)
    scratch = np.empty((CHUNK if gear else 0, 3))   # the corrector's da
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
        if gear:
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
            _predict_rows(c0, c1, cfg, frictional, p)
            if not rebuild:
                rebuild = moved_half_skin(pos[r], nl_ref[r], half)
        else:
            e = _energy(e, vel[r], omega[r], mass[r], inertia[r])
            rebuild = rebuild or needs_rebuild(pos[r], nl_ref[r], vel[r], dt, skin)
    return e, rebuild


@njit(cache=True, fastmath=FMA, parallel=True)
def _predict_blocks(blocks, cfg, frictional, p):
    """:func:`_predict_rows` over the particle blocks ``blocks.rows``, in parallel."""
    rows = blocks.rows      # (as forces_blocks)
    for b in prange(rows.shape[0] - 1):
        _predict_rows(rows[b], rows[b + 1], cfg, frictional, p)


@njit(cache=True, fastmath=FMA, parallel=True)
def _finish_blocks(blocks, cfg, frictional, predict, p, nl):
    """:func:`_finish_rows` over the particle blocks ``blocks.rows``, in parallel. Returns
    ``(kinetic_energy, rebuild)``, the blocks' energies added in block order."""
    rows, energy, rebuilds = blocks.rows, blocks.energy, blocks.rebuild   # (as forces_blocks)
    nb = rows.shape[0] - 1
    for b in prange(nb):
        r = _finish_rows(rows[b], rows[b + 1], cfg, frictional, predict, p, nl)
        energy[b] = r[0]
        rebuilds[b] = r[1]
    e = 0.0
    rebuild = False
    for b in range(nb):
        e += energy[b]
        rebuild = rebuild or rebuilds[b]
    return 0.5 * e, rebuild


@njit(cache=True, fastmath=FMA)
def kinetic_energy(p):
    """Translational plus rotational kinetic energy (J) of the particles."""
    return 0.5 * _energy(0.0, p.vel, p.omega, p.mass, p.inertia)


@njit(cache=True, fastmath=FMA)
def advance(n_steps, step0, cfg, law, p, nl, w):
    """Advance up to ``n_steps`` steps of ``cfg.dt`` (s) in place.

    Wall ``k`` sits at ``w.offset0[k] + w.speed[k] * t`` with ``t = (step0 + s) dt`` the
    stage time, so a resumed run puts walls exactly where an uninterrupted one does. Returns
    ``(steps_done, status, max_overlap_ratio, particle, kinetic_energy, nl, rebuilds)``: the
    ratio is the largest over the steps done, or the offending step's for the guard; status
    is a :class:`granular.engine.status.Status` value, DONE, OVERLAP or NONFINITE (the guard:
    the state is that after the offending step; after NONFINITE the positions and
    velocities may already be predicted for the next one); ``nl`` the neighbour list now.
    ``w.work[0]`` accumulates the work (J) the moving walls do on the particles,
    ``-dt sum_k wall_force_k . v_k`` each step.

    A step is: the first half-step (Gear-5 predictor, or Verlet's kick and drift), forces,
    then in one pass the second half-step, the kinetic energy, and already the next step's
    first half (:func:`_finish_rows`; not after the last step, nor after a guard stop, so
    the state returned is always a corrected one). The Verlet list is rebuilt here, when
    a particle has moved half the skin from where it was built (at the predicted positions
    of the next force evaluation, or, after the last step, the look-ahead test of the
    corrected state), or a wall half the skin from ``w.ref``, where it stood when the wall
    mask was made (:func:`granular.engine.neighbours.wall_mask`; both are made again in
    place, :func:`granular.engine.neighbours.rebuild_list`):
    the returned list replaces the engine's, ``rebuilds`` counts them. The call returns one
    step after a rebuild (fewer steps done than asked, status DONE), so that the caller
    drops the old list and history: the arrays it passed in stay alive until it returns, and
    a second rebuild in the same call would hold three lists at once. Where in a run the
    list is rebuilt does not change the results: the forces come from the pairs in contact,
    in row order, and every valid list holds all of them (and every valid wall mask all the
    wall contacts). So each new list takes its own skin (m),
    :func:`granular.engine.neighbours.adaptive_skin` of the velocities between
    ``cfg.skin_min`` and ``cfg.skin_max``.

    ``cfg.threads`` 1 runs the serial kernels; more run the parallel ones on that many fixed
    blocks (:mod:`granular.engine.parallel`), the same result up to the order of summation.
    """
    no_rec = Records(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64),
                     np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)))
    n = p.pos.shape[0]
    offset, offset0, speed, w_ref, w_force, w_vel, work = (w.offset, w.offset0, w.speed, w.ref,
                                                         w.force, w.vel, w.work)
    n_walls = offset.shape[0]
    dt = cfg.dt
    frictional = law.frictional
    parallel = cfg.threads > 1
    # The row blocks of the forces are also the particle blocks of the integration, so a
    # thread mostly works on the same particles throughout a step.
    blocks = make_blocks(nl, n_walls, cfg.threads)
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
        for kw in range(n_walls):
            offset[kw] = offset0[kw] + speed[kw] * t_next
        if not predicted:
            if parallel:
                _predict_blocks(blocks, cfg, frictional, p)
            else:
                _predict_rows(0, n, cfg, frictional, p)
        if parallel:
            worst, worst_p = forces_blocks(p, nl, w, law, dt, True, blocks)
        else:
            _, worst, worst_p = forces(p, nl, w, law, dt, True, no_rec)
        for kw in range(n_walls):
            work[0] -= dt * (w_force[kw, 0] * w_vel[kw, 0] + w_force[kw, 1] * w_vel[kw, 1]
                             + w_force[kw, 2] * w_vel[kw, 2])
        # corrector (or second kick), kinetic energy, next predictor and rebuild test in one pass
        predicted = k + 1 < last and not worst > cfg.max_overlap
        if parallel:
            ke, rebuild = _finish_blocks(blocks, cfg, frictional, predicted, p, nl)
        else:
            e, rebuild = _finish_rows(0, n, cfg, frictional, predicted, p, nl)
            ke = 0.5 * e
        peak = max(peak, worst)
        if not np.isfinite(ke):
            return k + 1, _NONFINITE, worst, worst_p, ke, nl, rebuilds
        if worst > cfg.max_overlap:
            return k + 1, _OVERLAP, worst, worst_p, ke, nl, rebuilds
        # a moving wall half the skin from where the wall mask was made, at the next force
        # evaluation: rebuild too (the mask holds while walls and particles each move less)
        t_after = (step0 + k + 2) * dt
        if not rebuild and n_walls > 0:
            rebuild = walls_moved(w, t_after, nl.skin)
        if rebuild:
            for kw in range(n_walls):     # the mask is made for the walls of the next step
                w_ref[kw] = offset0[kw] + speed[kw] * t_after
            nl = rebuild_list(cfg, frictional, p, nl, w)
            rebuilds += 1
            last = min(last, k + 2)
            blocks = make_blocks(nl, n_walls, cfg.threads)
    return last, _DONE, peak, worst_p, ke, nl, rebuilds
