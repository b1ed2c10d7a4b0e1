"""The stress tensor of the assembly from its contact forces (Eq. 1) and its wall reactions (Eq. 2).

Units: Pa, N, m. Compression is negative. A state is the dict of
:meth:`granular.engine.engine.Engine.full_state` or of
:func:`granular.io.datasets.state_from_dataset` (contact rows: ``contact_force`` is the force
on ``contact_first`` at ``contact_point``; the second particle of a pair row receives its
negative; a wall row's second is the wall).

Eq. 1, in the particle-centred form of docs/formulas.md ("Averaging identities"):

    sigma_ij = (1/V) sum_p sum_{c of p} F_i^c l_j^c,    l^c = x^c - x^p  (the paper's d_cij)

over every particle's contacts, walls included, with V the current box volume. The first index
is the force's, the second the lever's, as in the paper; asymmetry is kept as computed (the
paper reads it as a lack of equilibrium). At static equilibrium in a box (floor z = 0, top
force T, weight W, centre of mass z_bar, height H, footprint A) it gives
``sigma_33 = -(T + W z_bar/H)/A`` and ``sigma_11 = -(mean x-wall force)/(x-face area)``,
because wall contact points lie on the wall planes (:mod:`granular.engine.contact`).

Eq. 2: ``sigma_ii = -(mean reaction of the two walls normal to i)/A_i``, A_i the current face
area; with one of the two walls absent, the one present. Where along the height the lateral
walls are loaded: :func:`lateral_wall_pressure`.
"""

import numpy as np

from ..model.scene import WALL_LABELS

_AXIS = {"x": 0, "y": 1, "z": 2}


def box_bounds(state):
    """``(lower, upper)`` (m) of the box of a state: the wall planes where walls exist, else
    the extreme particle surfaces (a settled state has no top wall: its top is the highest
    particle's top)."""
    pos, r = np.asarray(state["position"]), np.asarray(state["radius"])
    lower, upper = (pos - r[:, None]).min(axis=0), (pos + r[:, None]).max(axis=0)
    for label, x in zip(state["wall_labels"], state["wall_position"]):
        (lower if label.endswith("min") else upper)[_AXIS[label[0]]] = x
    return lower, upper


def box_volume(state):
    """Current box volume (m^3), from :func:`box_bounds`."""
    lower, upper = box_bounds(state)
    return float(np.prod(upper - lower))


def particle_moments(state):
    """Per-particle sums ``s_p = sum_c F^c (x) l^c`` (N m), shape (N, 3, 3), index order
    (force, lever) as Eq. 1: a pair's term on its first particle, then every pair's on its
    second, each particle's terms added in that order."""
    pos = np.asarray(state["position"])
    first = np.asarray(state["contact_first"], dtype=np.int64)
    second = np.asarray(state["contact_second"], dtype=np.int64)
    f = np.asarray(state["contact_force"], dtype=float).reshape(-1, 3)
    c = np.asarray(state["contact_point"], dtype=float).reshape(-1, 3)
    pair = second >= 0
    j = second[pair]
    force = np.concatenate([f, -f[pair]])                        # on the particle
    lever = np.concatenate([c - pos[first], c[pair] - pos[j]])   # from its centre
    # the nine components column by column: numpy's broadcast of (M, 3, 1) by (M, 1, 3)
    # runs an inner loop of three elements, nine products of M run long loops
    terms = np.stack([force[:, a] * lever[:, b] for a in range(3) for b in range(3)])
    return scatter_add(np.concatenate([first, j]), terms, len(pos)).reshape(-1, 3, 3)


def scatter_add(index, columns, n):
    """``out[index[k], q] += columns[q, k]`` over k in order into zeros, shape (n, Q):
    ``np.add.at``'s sums bit for bit (each row's terms added one by one in the same order),
    by one ``np.bincount`` a column, which is faster (Eq. 1 is taken at every sample of a
    run: benchmarks/README.md, "Start-up")."""
    return np.stack([np.bincount(index, weights=col, minlength=n) for col in columns], axis=1)


def eq1(state, volume=None):
    """Eq. 1: the average stress tensor (3, 3) in Pa over the box (or ``volume``, m^3)."""
    v = box_volume(state) if volume is None else volume
    return particle_moments(state).sum(axis=0) / v


def face_areas(lower, upper):
    """Areas (m^2) of the faces normal to x, y, z of the box [lower, upper]."""
    e = np.asarray(upper, float) - np.asarray(lower, float)
    return np.stack([e[..., 1] * e[..., 2], e[..., 0] * e[..., 2], e[..., 0] * e[..., 1]], axis=-1)


def eq2(wall_force, lower, upper, present=None):
    """Eq. 2: normal stresses (3,) in Pa from the forces (N) the particles exert on the six
    walls (``wall_force`` (..., 6, 3), labels x_min..z_max), for the box [lower, upper].

    ``present`` (6,) marks the walls the run has; a pair with one wall missing uses the other
    alone. Works over leading (time) dimensions when lower/upper broadcast against them."""
    wf = np.asarray(wall_force, float)
    present = np.ones(6, bool) if present is None else np.asarray(present, bool)
    out = np.zeros(wf.shape[:-2] + (3,))
    area = face_areas(lower, upper)
    for ax in range(3):
        lo, hi = 2 * ax, 2 * ax + 1
        # a compressed x_min wall is pushed to -x, x_max to +x: reactions as magnitudes
        r = [(-wf[..., lo, ax]) if present[lo] else None, wf[..., hi, ax] if present[hi] else None]
        r = [x for x in r if x is not None]
        if r:
            out[..., ax] = -sum(r) / len(r) / area[..., ax]
    return out


def vertical_balance(wall_force, weight):
    """``(equilibrium_error, lateral_fraction)`` from wall forces (..., 6, 3) (N) and the
    weight W (N).

    ``lateral_fraction`` = vertical force carried by the four lateral walls over W (by wall
    friction); ``equilibrium_error`` = |R_bottom - R_top + R_lateral - W|/W, the imbalance of
    all vertical reactions against the weight (for frictionless walls it is the simpler
    |R_bottom,z - R_top,z - W|/W; docs/physics.md, "Stress")."""
    wf = np.asarray(wall_force, float)
    bottom = -wf[..., WALL_LABELS.index("z_min"), 2]
    top = wf[..., WALL_LABELS.index("z_max"), 2]
    lateral = 0.0 - wf[..., :4, 2].sum(axis=-1)   # 0.0 - x: no "-0" for frictionless walls
    return np.abs(bottom - top + lateral - weight) / weight, lateral / weight


def particle_force_sum(state, walls=False):
    """Sum of the contact force magnitudes on each particle (N), shape (N,): the paper's
    Sigma_{j != i} |F_ij| of Figs. 3 and 6 (particle-particle contacts; wall contacts too
    with ``walls=True``)."""
    n = len(state["position"])
    first = np.asarray(state["contact_first"], np.int64)
    second = np.asarray(state["contact_second"], np.int64)
    mag = np.linalg.norm(np.asarray(state["contact_force"], float).reshape(-1, 3), axis=1)
    out = np.zeros(n)
    pair = second >= 0
    keep = np.ones(len(first), bool) if walls else pair
    np.add.at(out, first[keep], mag[keep])
    np.add.at(out, second[pair], mag[pair])
    return out


def lateral_wall_pressure(state, edges):
    """The normal pressure (Pa, compression positive) of the particles on the four lateral
    walls by height: for each band [edges[k], edges[k+1]) of contact-point height z (m), the
    normal force of the wall contact rows there over the band's area on all the lateral walls
    present (their widths from :func:`box_bounds`). Shape (len(edges) - 1,). The bands
    together give the mean of Eq. 2's lateral reactions over the packing's height."""
    lower, upper = box_bounds(state)
    second = np.asarray(state["contact_second"], np.int64)
    force = np.asarray(state["contact_force"], float).reshape(-1, 3)
    z = np.asarray(state["contact_point"], float).reshape(-1, 3)[:, 2]
    edges = np.asarray(edges, float)
    total, width = np.zeros(len(edges) - 1), 0.0
    for label in WALL_LABELS[:4]:
        if label not in state["wall_labels"]:
            continue
        axis = _AXIS[label[0]]
        rows = second == -1 - WALL_LABELS.index(label)
        total += np.histogram(z[rows], edges, weights=np.abs(force[rows, axis]))[0]
        width += float(upper[1 - axis] - lower[1 - axis])
    return total / (width * np.diff(edges))
