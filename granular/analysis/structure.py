"""The structure of a packing: coordination, bond-orientational order (Q6), crystal-like
particles and the layering at the walls.

Units: m for positions, radii, distances and the box; number densities normalised by the
packing's mean number density (1); every order parameter, fraction and coordination number
is a pure number (1). A wall is a label of :data:`granular.model.scene.WALL_LABELS` and the
coordinate of its plane (m); the distance of a particle from a wall is that of its centre.
Nothing here needs forces: contacts are geometric overlaps.

- Neighbours (:func:`neighbours`): ``"contacts"``, the pairs that overlap,
  |x_i - x_j| < r_i + r_j; or ``"cutoff"``, the pairs closer than a distance r_c
  (for this project's radii 0.030-0.035 m, :data:`CUTOFF` mean diameters, inside the first
  minimum of g(r), which lies at 1.2-1.4 diameters in a dense random packing).
- Steinhardt's order (Steinhardt, Nelson & Ronchetti 1983, Phys. Rev. B 28, 784, Eqs. 1-3):
  per particle q_6m(i) = (1/N_b(i)) sum_{j in N(i)} Y_6m(r_ij^), and
  q_6(i) = sqrt(4 pi/13 sum_m |q_6m(i)|^2); globally Q_6m = sum_i sum_j Y_6m / sum_i N_b(i),
  the average over every bond, and Q_6 = sqrt(4 pi/13 sum_m |Q_6m|^2). With the nearest
  neighbours of the perfect lattice, Q_6 is 0.5745 (fcc, 12), 0.4848 (hcp, 12), 0.5107 (bcc,
  8 + 6 = 14) and 0.3536 (simple cubic, 6); for N_b bonds of random directions
  E[Q_6^2] = 1/N_b (by the addition theorem), so an isotropic packing gives Q_6 ~ N_b^-1/2.
- Crystal-like particles (ten Wolde, Ruiz-Montero & Frenkel 1996, J. Chem. Phys. 104, 9932;
  the thresholds of Auer & Frenkel 2004, J. Chem. Phys. 120, 3015): a bond i-j is
  crystal-like where the normalised dot product
  d_6(i, j) = Re sum_m q_6m(i) q_6m(j)* / (|q_6(i)| |q_6(j)|) exceeds :data:`BOND_THRESHOLD`,
  and a particle is crystal-like with at least :data:`MIN_CRYSTAL_BONDS` such bonds
  (|q_6(i)| the norm of the 13-vector).
- Coordination (:func:`coordination`): Z = 2 N_pp / N over the particle pairs, Z_walls with
  every wall contact added, and the mechanical Z_m of the particles left after removing, over
  and over, those with fewer than ``min_contacts`` contacts (rattlers; walls counted).
- Layering (:func:`wall_profiles`): the number density of centres at distance h from each
  lateral wall, n(h)/n_bar; a contact layer at h = r, then layers about a diameter apart in an
  ordered packing and a quickly damped oscillation in a random one. Scalars: the areal
  coverage of the contact layer (sum of pi r^2 of the particles touching the wall over the wall
  area: 0.907 for a hexagonal layer, 0.785 for a square one, about 0.55 for a random one) and
  the amplitude of the first oscillation after it (second peak minus the minimum before it).
"""

import math

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import lpmv

L = 6
"""The order of the bond-orientational order parameter."""

CUTOFF = 1.3
"""Default neighbour cutoff of the ``"cutoff"`` rule, in mean diameters (1)."""

BOND_THRESHOLD = 0.7
"""d_6 above which a bond is crystal-like (1; Auer & Frenkel 2004)."""

MIN_CRYSTAL_BONDS = 7
"""Crystal-like bonds a particle needs to be crystal-like (Auer & Frenkel 2004)."""

LATERAL = ("x_min", "x_max", "y_min", "y_max")
"""The walls whose normal profiles are measured."""

_AXIS = {"x": 0, "y": 1, "z": 2}


def spherical_harmonics(unit, degree=L):
    """Y_lm(u) of unit vectors ``unit`` (n, 3), l = ``degree``: complex, (n, 2l+1),
    m = -l..l, with the Condon-Shortley phase (Y_l,-m = (-1)^m conj(Y_lm))."""
    unit = np.atleast_2d(np.asarray(unit, float))
    cos_t = np.clip(unit[:, 2], -1.0, 1.0)
    phi = np.arctan2(unit[:, 1], unit[:, 0])
    out = np.empty((len(unit), 2 * degree + 1), complex)
    for m in range(degree + 1):
        norm = math.sqrt((2 * degree + 1) / (4 * math.pi)
                         * math.factorial(degree - m) / math.factorial(degree + m))
        y = norm * lpmv(m, degree, cos_t) * np.exp(1j * m * phi)
        out[:, degree + m] = y
        out[:, degree - m] = (-1) ** m * np.conj(y)
    return out


def neighbours(position, radius, rule="contacts", cutoff=None):
    """The neighbour pairs (P, 2) (i < j) of the particles at ``position`` (N, 3, m) with
    ``radius`` (N, m): ``"contacts"`` those that overlap; ``"cutoff"`` those closer than
    ``cutoff`` (m; default :data:`CUTOFF` mean diameters)."""
    position = np.asarray(position, float)
    radius = np.asarray(radius, float)
    tree = cKDTree(position)
    if rule == "contacts":
        pairs = tree.query_pairs(2.0 * radius.max(), output_type="ndarray")
        d = np.linalg.norm(position[pairs[:, 0]] - position[pairs[:, 1]], axis=1)
        return pairs[d < radius[pairs[:, 0]] + radius[pairs[:, 1]]]
    if rule == "cutoff":
        if cutoff is None:
            cutoff = CUTOFF * 2.0 * radius.mean()
        return tree.query_pairs(cutoff, output_type="ndarray")
    raise ValueError(f"neighbour rule {rule!r}: 'contacts' or 'cutoff'")


def _bond_sums(position, pairs):
    """Per particle sum_j Y_6m(r_ij^) (N, 13) and bond count N_b (N,). Y_6m is even in the
    bond's direction, so each pair adds the same harmonics to both its particles."""
    position = np.asarray(position, float)
    n = len(position)
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    bond = position[pairs[:, 1]] - position[pairs[:, 0]]
    y = spherical_harmonics(bond / np.linalg.norm(bond, axis=1)[:, None])
    sums = np.zeros((n, 2 * L + 1), complex)
    for end in (0, 1):
        np.add.at(sums, pairs[:, end], y)
    count = np.bincount(pairs.ravel(), minlength=n)
    return sums, count


def _invariant(qm):
    """sqrt(4 pi/13 sum_m |q_m|^2) along the last axis."""
    return np.sqrt(4.0 * np.pi / (2 * L + 1) * (np.abs(qm) ** 2).sum(axis=-1))


def q6(position, pairs, select=None):
    """Steinhardt's order of the bonds ``pairs`` (P, 2) between particles at ``position``
    (N, 3, m): ``(q6m, q6, count, Q6)`` with q6m (N, 13) complex (m = -6..6), the particles'
    q6 (N,; NaN without bonds), their bond counts N_b (N,) and the global Q6 over the bonds of
    the particles ``select`` (a mask, default all; module docstring)."""
    sums, count = _bond_sums(position, pairs)
    with np.errstate(invalid="ignore", divide="ignore"):
        q6m = sums / count[:, None]
    q6m[count == 0] = np.nan
    select = np.ones(len(count), bool) if select is None else np.asarray(select, bool)
    total = count[select].sum()
    big = _invariant(sums[select].sum(axis=0) / total) if total else np.nan
    return q6m, _invariant(q6m), count, float(big)


def crystal_bonds(q6m, pairs, threshold=BOND_THRESHOLD):
    """Per particle, the number of its bonds ``pairs`` whose normalised dot product d_6
    (module docstring) exceeds ``threshold`` (1), from q6m (N, 13) of :func:`q6`."""
    q6m = np.asarray(q6m)
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    unit = q6m / np.linalg.norm(q6m, axis=1)[:, None]
    d6 = np.real((unit[pairs[:, 0]] * np.conj(unit[pairs[:, 1]])).sum(axis=1))
    solid = pairs[np.nan_to_num(d6) > threshold]
    return np.bincount(solid.ravel(), minlength=len(q6m))


def crystal_like(q6m, pairs, threshold=BOND_THRESHOLD, min_bonds=MIN_CRYSTAL_BONDS):
    """Mask (N,) of the crystal-like particles: at least ``min_bonds`` bonds with d_6 above
    ``threshold`` (ten Wolde, Ruiz-Montero & Frenkel 1996)."""
    return crystal_bonds(q6m, pairs, threshold) >= min_bonds


def wall_distance(position, label, plane):
    """Distance (m) of the centres ``position`` (N, 3) from the plane ``plane`` (m) of wall
    ``label`` (positive inside the box)."""
    x = np.asarray(position, float)[:, _AXIS[label[0]]]
    return x - plane if label.endswith("min") else plane - x


def coordination(position, radius, walls, min_contacts=2, pairs=None):
    """Contacts of each particle (overlaps): a dict of ``pair_contacts`` (N,),
    ``wall_contacts`` (N,), ``z_pairs`` (2 N_pp/N), ``z_walls`` ((2 N_pp + N_pw)/N),
    ``z_mechanical`` (Z over the non-rattlers, walls counted; NaN if none are left) and
    ``rattler_fraction``, all 1. ``walls`` maps a wall label to its plane (m); rattlers are
    removed repeatedly while any particle has fewer than ``min_contacts`` contacts."""
    position = np.asarray(position, float)
    radius = np.asarray(radius, float)
    if pairs is None:
        pairs = neighbours(position, radius, "contacts")
    n = len(position)
    pair_count = np.bincount(np.asarray(pairs, np.int64).ravel(), minlength=n)
    wall_count = np.zeros(n, np.int64)
    for label, plane in walls.items():
        h = wall_distance(position, label, plane)
        wall_count += (h < radius) & (h > -radius)
    keep = np.ones(n, bool)
    while True:
        alive = keep[pairs[:, 0]] & keep[pairs[:, 1]]
        k = np.bincount(pairs[alive].ravel(), minlength=n) + wall_count
        drop = keep & (k < min_contacts)
        if not drop.any():
            break
        keep &= ~drop
    z_mech = float((k[keep]).mean()) if keep.any() else np.nan
    return {"pair_contacts": pair_count, "wall_contacts": wall_count,
            "z_pairs": float(pair_count.mean()),
            "z_walls": float((pair_count + wall_count).mean()),
            "z_mechanical": z_mech, "rattler_fraction": float(1.0 - keep.mean())}


def wall_profile(distance, area, mean_density, bin_width, depth):
    """n(h)/n_bar (1) of centres at distances ``distance`` (m) from one wall of ``area`` (m^2),
    in bins of ``bin_width`` (m) from 0 to ``depth`` (m); ``mean_density`` (m^-3) is n_bar.
    Returns ``(bin centres (m), profile)``."""
    edges = np.arange(0.0, depth + 0.5 * bin_width, bin_width)
    counts, _ = np.histogram(distance, edges)
    return 0.5 * (edges[1:] + edges[:-1]), counts / (area * bin_width * mean_density)


def layering(h, profile, radius):
    """Scalars of one wall's profile (:func:`wall_profile`, h in m) for particles of
    ``radius`` (m): ``first_peak`` (the contact layer's n/n_bar, the largest at h below
    r_max + a bin), ``second_peak`` (the largest from r_max + r_mean to r_max + 3 r_mean, the
    next layer a diameter on) and ``layering`` (second peak minus the smallest value between the
    two, 1)."""
    r = np.asarray(radius, float)
    rmax, rmean = r.max(), r.mean()
    step = h[1] - h[0]
    contact = h <= rmax + step
    second = (h >= rmax + rmean) & (h <= rmax + 3 * rmean)
    first_peak = float(profile[contact].max())
    k = int(np.flatnonzero(second)[np.argmax(profile[second])])
    between = (h > rmax) & (h < h[k])
    trough = float(profile[between].min()) if between.any() else float(profile[k])
    return {"first_peak": first_peak, "second_peak": float(profile[k]),
            "layering": float(profile[k]) - trough}


def wall_profiles(position, radius, walls, lower, upper, bin_width=None, depth=None):
    """Normal profiles n(h)/n_bar of the lateral walls present in ``walls`` (label -> plane,
    m), the packing between ``lower`` and ``upper`` (m; its top the highest particle's top
    where ``upper[2]`` is not finite). Bins of ``bin_width`` (m; default 0.05 mean diameters)
    to ``depth`` (m; default 5 mean diameters). Returns ``(h, {label: profile}, {label:
    layering scalars of :func:`layering`}, {label: contact-layer coverage})``."""
    position = np.asarray(position, float)
    radius = np.asarray(radius, float)
    d = 2.0 * radius.mean()
    bin_width = 0.05 * d if bin_width is None else bin_width
    depth = 5.0 * d if depth is None else depth
    lower, upper = np.asarray(lower, float), np.array(upper, float)
    if not np.isfinite(upper[2]):
        upper[2] = float((position[:, 2] + radius).max())
    size = upper - lower
    mean_density = len(position) / float(np.prod(size))
    h, profiles, scalars, coverage = None, {}, {}, {}
    for label in LATERAL:
        if label not in walls:
            continue
        normal = _AXIS[label[0]]
        area = float(np.prod(np.delete(size, normal)))
        dist = wall_distance(position, label, walls[label])
        h, profiles[label] = wall_profile(dist, area, mean_density, bin_width, depth)
        scalars[label] = layering(h, profiles[label], radius)
        touching = (dist < radius) & (dist > -radius)
        coverage[label] = float((np.pi * radius[touching] ** 2).sum() / area)
    return h, profiles, scalars, coverage


def interior(position, radius, walls, lower, margin=None):
    """Mask of the particles at least ``margin`` (m; default two mean diameters) from every
    wall in ``walls`` (label -> plane, m), from the floor ``lower[2]`` and from the highest
    centre (the free top)."""
    position = np.asarray(position, float)
    margin = 4.0 * np.mean(radius) if margin is None else margin
    keep = (position[:, 2] - lower[2] >= margin) & (position[:, 2].max() - position[:, 2]
                                                    >= margin)
    for label, plane in walls.items():
        keep &= wall_distance(position, label, plane) >= margin
    return keep


def measure(position, radius, walls, lower, upper, rule="cutoff", cutoff=None,
            threshold=BOND_THRESHOLD, min_bonds=MIN_CRYSTAL_BONDS, min_contacts=2,
            bin_width=None, depth=None):
    """The structure of one settled packing: particles at ``position`` (N, 3, m) of ``radius``
    (N, m) between ``lower`` and ``upper`` (m; ``upper[2]`` may be NaN for an open top) with
    ``walls`` (label -> plane, m). Q6 and the crystal-like particles use the neighbour
    ``rule`` (:func:`neighbours`), the coordination the contacts; the profiles' ``bin_width``
    and ``depth`` (m) are :func:`wall_profiles`'. Returns a dict:

    - per particle (N,): ``q6``, ``neighbour_count``, ``crystal_bonds``, ``crystal_like``
      (bool), ``pair_contacts``, ``wall_contacts``, ``interior`` (bool, :func:`interior`);
    - scalars (1): ``q6_global``, ``q6_interior`` (the bonds of the interior particles),
      ``q6_mean`` (mean of the particles' q6), ``crystal_fraction``,
      ``crystal_fraction_interior``, ``z_pairs``, ``z_walls``, ``z_mechanical``,
      ``rattler_fraction``, ``neighbours_mean``; ``cutoff`` (m, NaN for contacts) and
      ``mean_diameter`` (m);
    - ``wall_distance`` (m) and per lateral wall ``profile`` (n/n_bar), ``first_peak``,
      ``second_peak``, ``layering`` and ``coverage`` (:func:`wall_profiles`), as arrays over
      ``walls_measured`` (their labels);
    - ``settings``: the neighbour ``rule``, ``cutoff`` (m), ``threshold``, ``min_bonds`` and
      ``min_contacts``.
    """
    position = np.asarray(position, float)
    radius = np.asarray(radius, float)
    if rule == "cutoff" and cutoff is None:
        cutoff = CUTOFF * 2.0 * radius.mean()
    pairs = neighbours(position, radius, rule, cutoff)
    contacts = pairs if rule == "contacts" else neighbours(position, radius, "contacts")
    inner = interior(position, radius, walls, lower)
    q6m, q, count, big = q6(position, pairs)
    _, _, _, big_inner = q6(position, pairs, select=inner)
    bonds = crystal_bonds(q6m, pairs, threshold)
    crystal = bonds >= min_bonds
    coord = coordination(position, radius, walls, min_contacts, contacts)
    h, profiles, scalars, coverage = wall_profiles(position, radius, walls, lower, upper,
                                                   bin_width, depth)
    labels = list(profiles)
    return {
        "q6": q, "neighbour_count": count, "crystal_bonds": bonds, "crystal_like": crystal,
        "pair_contacts": coord["pair_contacts"], "wall_contacts": coord["wall_contacts"],
        "interior": inner,
        "q6_global": big, "q6_interior": big_inner, "q6_mean": float(np.nanmean(q)),
        "crystal_fraction": float(crystal.mean()),
        "crystal_fraction_interior": float(crystal[inner].mean()) if inner.any() else np.nan,
        **{k: coord[k] for k in ("z_pairs", "z_walls", "z_mechanical", "rattler_fraction")},
        "neighbours_mean": float(count.mean()),
        "cutoff": float(cutoff) if rule == "cutoff" else np.nan,
        "mean_diameter": float(2.0 * radius.mean()),
        "walls_measured": labels, "wall_distance": h,
        "profile": np.array([profiles[k] for k in labels]),
        **{name: np.array([scalars[k][name] for k in labels])
           for name in ("first_peak", "second_peak", "layering")},
        "coverage": np.array([coverage[k] for k in labels]),
        "settings": {"rule": rule, "cutoff": float(cutoff) if rule == "cutoff" else np.nan,
                     "threshold": threshold, "min_bonds": min_bonds,
                     "min_contacts": min_contacts},
    }


def of_state(state, lower=None, upper=None, **options):
    """:func:`measure` of a state dict (:func:`granular.io.datasets.state_from_dataset`): its
    walls from ``wall_labels`` and ``wall_position``, its box from them (``lower``/``upper``, m,
    where given; an absent wall's coordinate from the particles, the top open)."""
    pos, r = np.asarray(state["position"], float), np.asarray(state["radius"], float)
    walls = dict(zip(state["wall_labels"], map(float, state["wall_position"])))
    lo = (pos - r[:, None]).min(axis=0) if lower is None else np.array(lower, float)
    hi = np.full(3, np.nan) if upper is None else np.array(upper, float)
    for label, plane in walls.items():
        (lo if label.endswith("min") else hi)[_AXIS[label[0]]] = plane
    for a in range(2):
        if not np.isfinite(hi[a]):
            hi[a] = float((pos[:, a] + r).max())
    return measure(pos, r, walls, lo, hi, **options)
