"""Contact search: Verlet neighbour lists built in O(N) from a cell list.

Units: metres. A list holds every pair (i, j), i < j, whose surfaces are closer than the skin
``s``: ``|x_i - x_j| < R_i + R_j + s``. It stays valid while no particle has moved more than
``s/2`` since it was built, so it is rebuilt only then (``needs_rebuild``).

Walls have a list too, one bit per wall and particle (:func:`wall_mask`): the frictional
kernel checks wall w against particle i only while bit w is set, i.e. when their gap at the
list's reference positions was below the skin: every particle would otherwise test every
wall (and its history) at every step, while only those near the sides touch one. (The
frictionless kernel tests every wall: there the test is cheaper than reading the mask.
benchmarks/README.md, "Wall mask".) The mask stays valid while the particles have moved less
than half the skin (the list's own test) and each wall less than half the skin since the mask
was made (a moving wall triggers the rebuild: :func:`walls_moved`).

Layout (compressed rows, sorted): the partners of particle i are ``nl_j[nl_start[i]:
nl_start[i+1]]`` in increasing order. Sorted rows let :func:`carry_history` hand each
surviving pair its tangential displacement in one merge pass when the list is rebuilt.

On more than one thread (:mod:`granular.engine.parallel`) a rebuild searches the rows and carries
the history in blocks of rows in parallel (:func:`build_blocks`, :func:`carry_history_blocks`):
a list is integers and a history is copied, so the result is the serial one exactly.

The rebuild is here too: :func:`rebuild_list` makes the new list (its skin from
:func:`adaptive_skin`), carries the history over and makes the wall mask; its tests are
:func:`moved_half_skin` (positions already predicted for the next force evaluation),
:func:`needs_rebuild` (a corrected state, looking a step ahead) and :func:`walls_moved`;
:func:`make_blocks` cuts a new list into the blocks of a parallel step. The stepping loop
that runs the tests and rebuilds is :func:`granular.engine.integrate.advance`; the engine
rebuilds at set-up and rewind (:mod:`granular.engine.engine`, :mod:`granular.engine.guard`).
"""

import numpy as np
from numba import njit, prange

from .cache import lock_numba_cache
from .contact import FMA, far_capacity
from .parallel import row_blocks
from .state import Blocks, Neighbours

lock_numba_cache()   # saves to numba's cache one process at a time (granular.engine.cache)

# Cells are never more than this many per particle (plus a floor): a few particles flying far
# apart must not allocate a huge empty grid.
_CELLS_PER_PARTICLE = 8
_MIN_CELLS = 4096


@njit(cache=True, inline="always")
def _cells(pos, radius, skin):
    """The particles sorted into cubic cells of side ``2 R_max + skin`` (m), so that every
    partner of a particle lies in its own cell or the 26 around it: ``(dims, cid, first,
    order, spos, srad, densest)``, the grid's cells along x, y, z, each particle's cell
    ``(cx dims[1] + cy) dims[2] + cz``, cell c's particles at ``first[c]:first[c+1]`` of
    ``order`` (their indices, increasing), ``spos`` and ``srad`` (their positions and radii
    in that order), and the most particles in one cell."""
    n = pos.shape[0]
    rmax = radius.max()
    lo = np.empty(3)
    hi = np.empty(3)
    for d in range(3):
        lo[d] = pos[:, d].min()
        hi[d] = pos[:, d].max()
    cell = 2.0 * rmax + skin
    limit = max(_CELLS_PER_PARTICLE * n, _MIN_CELLS)
    while True:
        # count cells in floating point: an integer product overflows for far-flung particles
        cells = 1.0
        for d in range(3):
            cells *= np.floor((hi[d] - lo[d]) / cell) + 1.0
        if cells <= limit:
            break
        cell *= 1.5
    dims = np.empty(3, dtype=np.int64)
    total = 1
    for d in range(3):
        dims[d] = int((hi[d] - lo[d]) / cell) + 1
        total *= dims[d]
    # counting sort by cell (stable: a cell's particles in increasing index), with the
    # positions and radii copied in that order: the search reads each neighbouring column
    # of three cells as one contiguous run instead of chasing a linked list through memory,
    # and tests its candidates without branches (benchmarks/README.md, "Cell list")
    # (int32 indices and a row buffer sized by the densest cell: the temporaries are a
    # build's peak of memory)
    cid = np.empty(n, dtype=np.int32)
    first = np.zeros(total + 1, dtype=np.int64)
    for i in range(n):
        c = 0
        for d in range(3):
            k = int((pos[i, d] - lo[d]) / cell)
            if k >= dims[d]:
                k = dims[d] - 1
            c = c * dims[d] + k
        cid[i] = c
        first[c + 1] += 1
    densest = 0
    for c in range(total):
        densest = max(densest, first[c + 1])    # still cell c's count here
        first[c + 1] += first[c]
    fill = first[:total].copy()
    order = np.empty(n, dtype=np.int32)
    spos = np.empty((n, 3))
    srad = np.empty(n)
    for i in range(n):
        s = fill[cid[i]]
        fill[cid[i]] += 1
        order[s] = i
        spos[s, 0] = pos[i, 0]
        spos[s, 1] = pos[i, 1]
        spos[s, 2] = pos[i, 2]
        srad[s] = radius[i]
    return dims, cid, first, order, spos, srad, densest


@njit(cache=True, inline="always")
def _search_rows(i0, i1, pos, radius, skin, dims, cid, first, order, spos, srad, row,
                 nl_start, nl_j, m):
    """Rows ``i0, i0+1, ...`` of the list, from the cells of :func:`_cells`, written into
    ``nl_j`` from entry ``m`` on (row i ends at ``nl_start[i+1]``) while they fit; ``row``
    holds a row's candidates (room for 27 cells of the densest). Returns ``(i, m)``: the
    first row not written (``i1`` when all were) and the end of those written."""
    for i in range(i0, i1):
        nrow = 0
        pix, piy, piz = pos[i, 0], pos[i, 1], pos[i, 2]
        ri = radius[i]
        cx = cid[i] // (dims[1] * dims[2])
        cy = (cid[i] // dims[2]) % dims[1]
        cz = cid[i] % dims[2]
        z0 = max(cz - 1, 0)
        z1 = min(cz + 2, dims[2])
        for a in range(max(cx - 1, 0), min(cx + 2, dims[0])):
            for b in range(max(cy - 1, 0), min(cy + 2, dims[1])):
                column = (a * dims[1] + b) * dims[2]
                for s in range(first[column + z0], first[column + z1]):
                    j = np.int64(order[s])
                    dx = pix - spos[s, 0]
                    dy = piy - spos[s, 1]
                    dz = piz - spos[s, 2]
                    reach = ri + srad[s] + skin
                    # written without branches: j > i is a coin toss for the predictor
                    row[nrow] = j
                    nrow += (j > i) & (dx * dx + dy * dy + dz * dz < reach * reach)
        if m + nrow > nl_j.shape[0]:
            return i, m
        # insertion sort: rows are short
        for p in range(1, nrow):
            v = row[p]
            q = p - 1
            while q >= 0 and row[q] > v:
                row[q + 1] = row[q]
                q -= 1
            row[q + 1] = v
        for p in range(nrow):
            nl_j[m + p] = row[p]
        m += nrow
        nl_start[i + 1] = m
    return i1, m


@njit(cache=True)
def _fitted(nl_j, m):
    """The first ``m`` entries of a list buffer: a tight copy when much room is left (else
    the view, which keeps the buffer)."""
    if nl_j.shape[0] - m > m // 8 + 64:
        return nl_j[:m].copy()
    return nl_j[:m]


@njit(cache=True)
def build(pos, radius, skin, capacity=0):
    """Build the Verlet list. Returns ``(nl_start (N+1,) int64, nl_j (P,) int64)``.

    ``capacity`` is the number of pairs to make room for at first (the list grows past it
    when needed; 0: 8 per particle): a rebuild passes a little more than its previous size."""
    n = pos.shape[0]
    nl_start = np.zeros(n + 1, dtype=np.int64)
    if n < 2:
        return nl_start, np.zeros(0, dtype=np.int64)
    dims, cid, first, order, spos, srad, densest = _cells(pos, radius, skin)
    row = np.empty(27 * densest, dtype=np.int64)    # room for every candidate of a particle
    nl_j = np.empty(capacity if capacity > 0 else 8 * n + 16, dtype=np.int64)
    i, m = _search_rows(0, n, pos, radius, skin, dims, cid, first, order, spos, srad, row,
                        nl_start, nl_j, 0)
    while i < n:          # out of room: twice as much, and on from the row that did not fit
        grown = np.empty(max(2 * nl_j.shape[0], m + row.shape[0]), dtype=np.int64)
        grown[:m] = nl_j[:m]
        nl_j = grown
        i, m = _search_rows(i, n, pos, radius, skin, dims, cid, first, order, spos, srad,
                            row, nl_start, nl_j, m)
    return nl_start, _fitted(nl_j, m)


@njit(cache=True, parallel=True)
def build_blocks(pos, radius, skin, old_start, n_blocks):
    """:func:`build` with the rows searched in ``n_blocks`` blocks in parallel (the same
    list: it does not depend on the blocks), for a rebuild: the blocks are balanced by the
    pairs of the previous list's rows ``old_start`` (N+1,), and each gets room for them and
    an eighth more. Should a block outgrow that, the list is built serially instead."""
    n = pos.shape[0]
    if n < 2 or n_blocks < 2:
        return build(pos, radius, skin, old_start[n] + old_start[n] // 8 + 64)
    dims, cid, first, order, spos, srad, densest = _cells(pos, radius, skin)
    blocks = row_blocks(old_start, 0, n_blocks)
    room = np.empty(n_blocks + 1, dtype=np.int64)     # block b writes at room[b]:room[b+1]
    room[0] = 0
    for b in range(n_blocks):
        old = old_start[blocks[b + 1]] - old_start[blocks[b]]
        room[b + 1] = room[b] + old + old // 8 + 64
    nl_start = np.zeros(n + 1, dtype=np.int64)
    nl_j = np.empty(room[n_blocks], dtype=np.int64)
    stop = np.empty(n_blocks, dtype=np.int64)
    count = np.empty(n_blocks, dtype=np.int64)
    rows = np.empty((n_blocks, 27 * densest), dtype=np.int64)
    for b in prange(n_blocks):
        # row ends counted from the block's own room; shifted below
        stop[b], count[b] = _search_rows(blocks[b], blocks[b + 1], pos, radius, skin, dims,
                                         cid, first, order, spos, srad, rows[b], nl_start,
                                         nl_j[room[b]:room[b + 1]], 0)
    for b in range(n_blocks):
        if stop[b] < blocks[b + 1]:
            return build(pos, radius, skin, room[n_blocks] + room[n_blocks] // 4)
    m = 0
    for b in range(n_blocks):     # the blocks' rows moved together (never forward: in place)
        for k in range(count[b]):
            nl_j[m + k] = nl_j[room[b] + k]
        for i in range(blocks[b], blocks[b + 1]):
            nl_start[i + 1] += m
        m += count[b]
    return nl_start, _fitted(nl_j, m)


@njit(cache=True)
def wall_mask(w, nl, radius):
    """Fill ``w.mask`` (N,) int64: bit k of ``mask[i]`` set when wall k (plane
    ``n_k . x = d_k`` at the offsets ``w.ref``) may touch particle i before the next rebuild,
    i.e. its gap ``n_k . x_i - d_k - R_i`` (m) at the list's reference positions ``nl.ref``
    is below the list's skin (a NaN gap counts as near). The tangential history ``w.xi``
    (N, W, 3) of a slot left out is zeroed (it already is: a slot leaves the mask only while
    out of contact, where the kernels zero it)."""
    ref, normal, xi = nl.ref, w.normal, w.xi
    for i in range(ref.shape[0]):
        m = 0
        for k in range(w.ref.shape[0]):
            gap = (ref[i, 0] * normal[k, 0] + ref[i, 1] * normal[k, 1]
                   + ref[i, 2] * normal[k, 2] - w.ref[k] - radius[i])
            if not gap >= nl.skin:
                m |= 1 << k
            elif xi.shape[0] > 0:
                xi[i, k, 0] = 0.0
                xi[i, k, 1] = 0.0
                xi[i, k, 2] = 0.0
        w.mask[i] = m


@njit(cache=True)
def walls_moved(w, t, skin):
    """True when a wall at time ``t`` (s), at ``w.offset0 + w.speed t``, lies half the skin
    (m) or more from where the wall mask was made (``w.ref``): the mask must be made again."""
    for k in range(w.ref.shape[0]):
        if not abs(w.offset0[k] + w.speed[k] * t - w.ref[k]) < 0.5 * skin:
            return True
    return False


@njit(cache=True)
def _carry_rows(i0, i1, old_start, old_j, old_xi, new_start, new_j, new_xi):
    """Rows ``i0:i1`` of :func:`carry_history` into ``new_xi`` (zero where a pair is new)."""
    for i in range(i0, i1):
        a = old_start[i]
        a_end = old_start[i + 1]
        for k in range(new_start[i], new_start[i + 1]):
            j = new_j[k]
            while a < a_end and old_j[a] < j:
                a += 1
            if a < a_end and old_j[a] == j:
                new_xi[k, 0] = old_xi[a, 0]
                new_xi[k, 1] = old_xi[a, 1]
                new_xi[k, 2] = old_xi[a, 2]


@njit(cache=True)
def carry_history(old_start, old_j, old_xi, new_start, new_j):
    """Tangential displacements (P_new, 3) for a new list, taken from the old one.

    A pair in both lists keeps its history; a new pair starts at zero. Pairs that left the
    list were out of contact (the skin guarantees it), so nothing real is dropped.
    """
    new_xi = np.zeros((new_j.shape[0], 3))
    _carry_rows(0, new_start.shape[0] - 1, old_start, old_j, old_xi, new_start, new_j, new_xi)
    return new_xi


@njit(cache=True, parallel=True)
def carry_history_blocks(old_start, old_j, old_xi, new_start, new_j, n_blocks):
    """:func:`carry_history` in ``n_blocks`` blocks of rows in parallel (the same result)."""
    new_xi = np.empty((new_j.shape[0], 3))
    blocks = row_blocks(new_start, 0, n_blocks)
    for b in prange(n_blocks):
        for k in range(new_start[blocks[b]], new_start[blocks[b + 1]]):
            new_xi[k, 0] = 0.0
            new_xi[k, 1] = 0.0
            new_xi[k, 2] = 0.0
        _carry_rows(blocks[b], blocks[b + 1], old_start, old_j, old_xi, new_start, new_j,
                    new_xi)
    return new_xi


@njit(cache=True)
def history_rows(xi):
    """Indices of the rows of a tangential history (P, 3) with a nonzero entry, in
    increasing order: ``np.flatnonzero(xi.any(axis=1))`` (-0.0 counts as zero there too),
    in one pass instead of numpy's slow reduction along a short axis (the engine's
    bookkeeping at every sample)."""
    out = np.empty(xi.shape[0], dtype=np.int64)
    m = 0
    for k in range(xi.shape[0]):
        if xi[k, 0] != 0.0 or xi[k, 1] != 0.0 or xi[k, 2] != 0.0:
            out[m] = k
            m += 1
    return out[:m].copy()


@njit(cache=True)
def history_pairs_into(nl_start, nl_j, xi, first, second, out):
    """The pairs ``(i, j)`` (i < j) of a list with a nonzero tangential history, written in
    list order into ``first``, ``second`` (int64) and their history (m) into ``out`` (C, 3),
    as far as their capacity C goes. Returns how many pairs there are (more than C: call again
    with larger arrays). A record of the history that does not need the list it was kept in
    (:func:`place_history` puts it into another), into arrays the caller keeps: the engine's
    last good sample refills the same ones (fresh ones would be faulted in page by page at
    every sample: benchmarks/README.md, "Last good copy")."""
    cap = first.shape[0]
    m = 0
    i = 0
    for k in range(xi.shape[0]):
        if xi[k, 0] != 0.0 or xi[k, 1] != 0.0 or xi[k, 2] != 0.0:
            if m < cap:
                while nl_start[i + 1] <= k:
                    i += 1
                first[m] = i
                second[m] = nl_j[k]
                for d in range(3):
                    out[m, d] = xi[k, d]
            m += 1
    return m


def history_pairs(nl_start, nl_j, xi):
    """:func:`history_pairs_into` into new arrays of the right size: ``(first, second, xi)``
    of the M pairs with a nonzero history, (M,), (M,) and (M, 3)."""
    none = np.empty(0, dtype=np.int64)
    m = history_pairs_into(nl_start, nl_j, xi, none, none, np.empty((0, 3)))
    first, second, out = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64), np.empty((m, 3))
    history_pairs_into(nl_start, nl_j, xi, first, second, out)
    return first, second, out


@njit(cache=True)
def place_history(nl_start, nl_j, first, second, xi, out):
    """Write the tangential displacement ``xi[m]`` (m) of pair ``(first[m], second[m])`` into
    its row of ``out`` (P, 3), the history of the list ``nl_start, nl_j``. A pair given as
    ``first > second`` is turned round, and its displacement with it (xi is that of the first
    particle relative to the second). Returns how many pairs the list does not hold (their
    history is not placed)."""
    missing = 0
    for m in range(first.shape[0]):
        a, b = first[m], second[m]
        i, j, sign = (a, b, 1.0) if a < b else (b, a, -1.0)
        lo, hi = nl_start[i], nl_start[i + 1]
        while lo < hi:                 # the row is sorted: bisect for j
            mid = (lo + hi) // 2
            if nl_j[mid] < j:
                lo = mid + 1
            else:
                hi = mid
        if lo < nl_start[i + 1] and nl_j[lo] == j:
            for d in range(3):
                out[lo, d] = sign * xi[m, d]
        else:
            missing += 1
    return missing


SKIN_STEPS = 5
"""Steps the fastest particle needs to cross half of a widened skin (:func:`adaptive_skin`)."""


@njit(cache=True)
def adaptive_skin(vel, dt, skin_min, skin_max):
    """Skin (m) for a list built now, from the velocities (m/s) and the step ``dt`` (s):
    ``skin_min``, or wide enough that the fastest particle needs :data:`SKIN_STEPS` steps to
    move half of it, at most ``skin_max``. Falling particles cross a narrow skin in a step or
    two, so the list would be rebuilt nearly every step; a packing at rest keeps the narrow
    one, whose list holds fewer pairs. (The forces do not depend on the list: any skin gives
    the same results.)"""
    v2 = 0.0
    for i in range(vel.shape[0]):
        v2 = max(v2, vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
    wide = 2.0 * SKIN_STEPS * dt * np.sqrt(v2)
    if not wide > skin_min:       # also for a NaN speed: the guard reports it
        return skin_min
    return min(wide, skin_max)


@njit(cache=True, fastmath=FMA)
def moved_half_skin(pos, ref, half):
    """True when some particle is ``half`` (m) or more from where the list was built
    (``ref``): the rebuild test of positions already predicted for the next force
    evaluation, so without :func:`needs_rebuild`'s look-ahead."""
    lim = half * half * (1.0 - 1e-9)     # a margin far above rounding: never late
    for i in range(pos.shape[0]):
        dx = pos[i, 0] - ref[i, 0]
        dy = pos[i, 1] - ref[i, 1]
        dz = pos[i, 2] - ref[i, 2]
        if dx * dx + dy * dy + dz * dz >= lim:
            return True
    return False


@njit(cache=True)
def needs_rebuild(pos, ref, vel, dt, skin):
    """True when some particle may pass ``skin/2`` from its position at the last build
    within the next step (displacement so far plus two steps at its current speed)."""
    half = 0.5 * skin
    for i in range(pos.shape[0]):
        if past_half_skin(pos[i, 0] - ref[i, 0], pos[i, 1] - ref[i, 1], pos[i, 2] - ref[i, 2],
                          vel[i, 0], vel[i, 1], vel[i, 2], dt, half):
            return True
    return False


@njit(cache=True)
def past_half_skin(dx, dy, dz, vx, vy, vz, dt, half):
    """One particle's part of :func:`needs_rebuild`: displacement ``d`` since the build and
    velocity ``v``; True when ``|d| + 2 dt |v| >= half`` (as ``half - 2 dt |v| <= 0`` or
    ``|d|^2 > (half - 2 dt |v|)^2``).

    Most particles of a dense packing have moved and move far less than that: when
    ``|d| < half/2`` and ``2 dt |v| < half/2`` (with a 1 % margin, far above rounding) the
    answer is False without the square root; otherwise the test is evaluated exactly as
    written, so the decision is the same in every case."""
    d2 = dx * dx + dy * dy + dz * dz
    v2 = vx ** 2 + vy ** 2 + vz ** 2
    quarter = 0.99 * half * half
    if 4.0 * d2 < quarter and 16.0 * dt * dt * v2 < quarter:
        return False
    lim = half - 2.0 * dt * np.sqrt(v2)
    return lim <= 0.0 or d2 > lim * lim


# -- the rebuild ---------------------------------------------------------------------------

@njit(cache=True, fastmath=FMA)
def rebuild_list(cfg, frictional, p, nl, w):
    """A new Verlet list at ``p.pos``, its skin (m) :func:`adaptive_skin` of the velocities
    between ``cfg.skin_min`` and ``cfg.skin_max``, with the tangential history carried over
    when ``frictional`` and the wall mask made for the walls at ``w.ref`` (the caller sets
    those offsets: where the walls stand at the next force evaluation). Returns a new
    :class:`granular.engine.state.Neighbours` whose reference positions are ``nl.ref`` set to
    ``p.pos`` in place (a new array would be one more while the old list is still held).
    ``cfg.threads`` above 1 searches the rows and carries the history in that many blocks in
    parallel: the same list and history."""
    skin = adaptive_skin(p.vel, cfg.dt, cfg.skin_min, cfg.skin_max)
    n_threads = cfg.threads
    xi = nl.xi
    if n_threads > 1:
        start, nbr = build_blocks(p.pos, p.radius, skin, nl.start, n_threads)
        if frictional:
            xi = carry_history_blocks(nl.start, nl.j, nl.xi, start, nbr, n_threads)
    else:
        start, nbr = build(p.pos, p.radius, skin, nl.j.shape[0] + nl.j.shape[0] // 8 + 64)
        if frictional:
            xi = carry_history(nl.start, nl.j, nl.xi, start, nbr)
    nl.ref[:] = p.pos
    nl = Neighbours(start, nbr, xi, nl.ref, skin)
    wall_mask(w, nl, p.radius)
    return nl


@njit(cache=True, fastmath=FMA)
def make_blocks(nl, n_walls, n_threads):
    """The :class:`granular.engine.state.Blocks` of a list on ``n_threads`` threads: one
    block of rows per thread, balanced by their pairs and fixed by the list and the count
    (deterministic), with room for each block's far reactions (none on one thread)."""
    rows = row_blocks(nl.start, n_walls, n_threads)
    far = far_capacity(nl, rows) if n_threads > 1 else 0
    return Blocks(rows, np.empty((n_threads, far), dtype=np.int64),
                  np.empty((n_threads, far, 6)), np.empty(n_threads, dtype=np.int64),
                  np.empty((n_threads, n_walls, 3)), np.empty(n_threads),
                  np.empty(n_threads, dtype=np.int64), np.empty(n_threads),
                  np.empty(n_threads, dtype=np.bool_))
