"""Exact volumes of spheres, caps, lenses and spheres clipped by axis-aligned walls.

Units: lengths in m, volumes in m^3 (any consistent unit works; nothing is scaled). Every
function is vectorised over numpy arrays with broadcasting, works in float64, and returns a
numpy array (a numpy scalar for scalar inputs).

Sign convention of plane distances (``beyond_planes_volume``): a plane at distance ``a`` from a
sphere's centre bounds the half-space "beyond" it, ``{x : x . n > a}`` for its unit normal
``n``. ``a > 0``: the centre is on the inside, at distance ``a`` from the plane;
``a < 0``: the centre itself lies beyond the plane, at distance ``|a|``. For a box wall this is
the distance of the centre from the wall measured into the box (positive inside the box).

Functions and formulas (sphere of radius R):

- ``sphere_volume(r)`` = 4/3 pi r^3.
- ``cap_volume(r, t)``: cap of height t, pi t^2 (3R - t)/3, t clipped to [0, 2R] (standard).
- ``lens_volume(r1, r2, d)``: intersection of two spheres at centre distance d,
  pi (R1 + R2 - d)^2 (d^2 + 2 d (R1 + R2) - 3 (R1 - R2)^2)/(12 d) for |R1 - R2| < d < R1 + R2,
  0 for d >= R1 + R2, the smaller sphere for d <= |R1 - R2| (Weisstein, MathWorld,
  "Sphere-Sphere Intersection").
- ``beyond_planes_volume(r, a[, b[, c]])``: the part of a sphere beyond one, two or three
  mutually orthogonal planes.

  * One plane: the cap of height R - a.
  * Two planes, a, b >= 0, w = sqrt(R^2 - a^2 - b^2) (0 when a^2 + b^2 >= R^2)
    (docs/formulas.md, "Exact volumes"; written with atan2 so a = 0 or b = 0 needs no
    special case)::

        V2 = 2/3 R^3 atan(R w/(a b)) - a (R^2 - a^2/3) acos(b/sqrt(R^2 - a^2))
             - b (R^2 - b^2/3) acos(a/sqrt(R^2 - b^2)) + 2/3 a b w

  * Three planes (corner), a, b, c >= 0 and a^2 + b^2 + c^2 < R^2 (else 0). docs/formulas.md
    gives this as the 1-D integral over z of the area of the disc slice beyond two orthogonal
    chords. Here it is in closed form, derived from the divergence theorem,
    V = (1/3) [R S - a A_x - b A_y - c A_z] (S: the spherical part of the boundary; A_x, A_y,
    A_z: the flat faces, closed-form disc-beyond-two-chords areas), where the spherical
    triangle's area S is given by Gauss-Bonnet. Its sides are the small circles x = a, y = b,
    z = c, with geodesic curvature a/(R sqrt(R^2 - a^2)), and its exterior angles are
    pi/2 + atan(a b/(R w_ab)). With w_ab = sqrt(R^2 - a^2 - b^2) (and cyclically), and
    phi_a = pi/2 - atan2(b, w_ab) - atan2(c, w_ac), the arc angle of the side x = a::

        V3 = R^3/3 (pi/2 - atan(ab/(R w_ab)) - atan(bc/(R w_bc)) - atan(ca/(R w_ca)))
             - a (R^2/2 - a^2/6) phi_a - b (R^2/2 - b^2/6) phi_b - c (R^2/2 - c^2/6) phi_c
             + (a b w_ab + b c w_bc + c a w_ca)/3 - a b c

    Checks: V3(0, 0, 0) = pi R^3/6, V3(a, b, 0) = V2(a, b)/2 (the same derivation gives back
    REFERENCE's V2 exactly). V3 agrees with REFERENCE's 1-D integral of the slice area, and
    with nested scipy quadrature, to about 1e-14 relative; tests/analysis/test_geometry.py
    asserts 1e-9.
  * Negative distances by complements, e.g. V2(-a, b) = cap(R - b) - V2(a, b) and
    V3(-a, b, c) = V2(b, c) - V3(a, b, c). In general the indicator of x > -a is 1 minus the
    indicator of -x > a, and the product over the planes is expanded.

- ``sphere_in_box_volume(center, r, lower, upper)``: volume of a sphere inside the box
  [lower, upper]. ``method="exact"`` (default) uses inclusion-exclusion over the walls,
  V = 4/3 pi R^3 - sum caps + sum edge terms V2 - sum corner terms V3. The beyond-lower and
  beyond-upper half-spaces of one axis are disjoint, so the inside indicator of each axis is
  1 - I_lower - I_upper. Expanding the product over the three axes gives 27 terms, each with
  at most one plane per axis. The sum is therefore exact for every configuration,
  including spheres that cross both walls of an axis (wider than the box) or whose centre
  lies outside the box. ``method="quadrature"`` is an independent check: Gauss-Legendre over
  z of the closed-form area of the disc slice inside the rectangle. The z range is split at
  every point where that area is not smooth, and each piece is mapped with
  z = z0 + L (3 t^2 - 2 t^3), which removes the square-root endpoint singularities. The
  two methods agree to about 1e-12 R^3.

Accuracy: the closed forms are exact up to rounding, about 1e-15 R^3 in absolute terms. Close
to the point where a volume vanishes (a^2 + b^2 -> R^2 and the like) the result is a difference
of O(R^3) terms, so its *relative* error grows there while the absolute error stays at
rounding level.
"""

import numpy as np

__all__ = [
    "sphere_volume",
    "cap_volume",
    "lens_volume",
    "beyond_planes_volume",
    "sphere_in_box_volume",
]

_HALF_PI = 0.5 * np.pi


def _out(x):
    """An array result, or a numpy scalar for 0-d results."""
    x = np.asarray(x, dtype=np.float64)
    return x[()] if x.ndim == 0 else x


def _radius(r):
    r = np.asarray(r, dtype=np.float64)
    if np.any(r < 0):
        raise ValueError("radius must be non-negative")
    return r


# --------------------------------------------------------------------------------------------
# spheres, caps, lenses


def sphere_volume(r):
    """Volume 4/3 pi r^3 of a sphere of radius ``r``."""
    r = _radius(r)
    return _out(4.0 / 3.0 * np.pi * r**3)


def _cap(r, t):
    t = np.clip(t, 0.0, 2.0 * r)
    return np.pi * t * t * (3.0 * r - t) / 3.0


def cap_volume(r, t):
    """Volume pi t^2 (3r - t)/3 of the cap of height ``t`` of a sphere of radius ``r``.

    ``t`` is clipped to [0, 2r]: t <= 0 gives 0, t >= 2r the whole sphere.
    """
    r = _radius(r)
    t = np.asarray(t, dtype=np.float64)
    return _out(_cap(r, t))


def lens_volume(r1, r2, d):
    """Volume of the intersection of spheres of radii ``r1``, ``r2`` at centre distance ``d``.

    0 for d >= r1 + r2; the smaller sphere's volume for d <= |r1 - r2|; otherwise
    pi (r1 + r2 - d)^2 (d^2 + 2 d (r1 + r2) - 3 (r1 - r2)^2)/(12 d) (MathWorld).
    """
    r1 = _radius(r1)
    r2 = _radius(r2)
    d = np.asarray(d, dtype=np.float64)
    if np.any(d < 0):
        raise ValueError("centre distance must be non-negative")
    r1, r2, d = np.broadcast_arrays(r1, r2, d)
    s = r1 + r2
    dr = r1 - r2
    inside = d <= np.abs(dr)
    apart = d >= s
    dd = np.where(inside | apart, 1.0, d)  # safe divisor
    v = np.pi * (s - dd) ** 2 * (dd * dd + 2.0 * dd * s - 3.0 * dr * dr) / (12.0 * dd)
    small = np.minimum(r1, r2)
    v = np.where(inside, 4.0 / 3.0 * np.pi * small**3, v)
    v = np.where(apart & ~inside, 0.0, v)
    return _out(v)


# --------------------------------------------------------------------------------------------
# beyond one, two, three orthogonal planes (non-negative distances first)


def _v1(r, a):
    """Beyond one plane at distance a (any sign): the cap of height r - a."""
    return _cap(r, r - a)


def _v2_pos(r, a, b):
    """Beyond two orthogonal planes at distances a, b >= 0 (REFERENCE's V2)."""
    w2 = r * r - a * a - b * b
    w = np.sqrt(np.maximum(w2, 0.0))
    v = (2.0 / 3.0 * r**3 * np.arctan2(r * w, a * b)
         - a * (r * r - a * a / 3.0) * np.arctan2(w, b)
         - b * (r * r - b * b / 3.0) * np.arctan2(w, a)
         + 2.0 / 3.0 * a * b * w)
    return np.where(w2 > 0.0, np.maximum(v, 0.0), 0.0)


def _v3_pos(r, a, b, c):
    """Beyond three orthogonal planes at distances a, b, c >= 0 (closed form, see module)."""
    r2 = r * r
    inside = r2 - a * a - b * b - c * c > 0.0
    wab = np.sqrt(np.maximum(r2 - a * a - b * b, 0.0))
    wbc = np.sqrt(np.maximum(r2 - b * b - c * c, 0.0))
    wca = np.sqrt(np.maximum(r2 - c * c - a * a, 0.0))
    phi_a = _HALF_PI - np.arctan2(b, wab) - np.arctan2(c, wca)
    phi_b = _HALF_PI - np.arctan2(c, wbc) - np.arctan2(a, wab)
    phi_c = _HALF_PI - np.arctan2(a, wca) - np.arctan2(b, wbc)
    v = (r**3 / 3.0 * (_HALF_PI - np.arctan2(a * b, r * wab) - np.arctan2(b * c, r * wbc)
                       - np.arctan2(c * a, r * wca))
         - a * (r2 / 2.0 - a * a / 6.0) * phi_a
         - b * (r2 / 2.0 - b * b / 6.0) * phi_b
         - c * (r2 / 2.0 - c * c / 6.0) * phi_c
         + (a * b * wab + b * c * wbc + c * a * wca) / 3.0
         - a * b * c)
    return np.where(inside, np.maximum(v, 0.0), 0.0)


def _signed_expansion(whole, by_count, r, dists):
    """Region beyond planes at signed distances ``dists`` (1 to 3 arrays), from non-negative ones.

    For a negative distance d the indicator of "beyond" is 1 - (indicator beyond the mirrored
    plane at -d); the product over the planes is expanded. ``by_count[k](r, *|d|)`` is the
    measure beyond k planes at non-negative distances, ``whole`` the measure with none.
    """
    n = len(dists)
    neg = [d < 0.0 for d in dists]
    absd = [np.abs(d) for d in dists]
    total = np.zeros(np.broadcast(r, *dists).shape)
    for mask in range(1 << n):
        coef = np.ones_like(total)
        for i in range(n):
            if mask >> i & 1:
                coef = coef * np.where(neg[i], -1.0, 1.0)
            else:
                coef = coef * np.where(neg[i], 1.0, 0.0)
        if not np.any(coef):
            continue
        chosen = [absd[i] for i in range(n) if mask >> i & 1]
        term = whole if not chosen else by_count[len(chosen)](r, *chosen)
        total = total + coef * term
    return total


def _beyond(r, *dists):
    """Sphere volume beyond 0 to 3 orthogonal planes at signed distances (broadcast arrays)."""
    if not dists:
        return 4.0 / 3.0 * np.pi * r**3 * np.ones(np.shape(r))
    if len(dists) == 1:
        return _v1(r, dists[0]) * np.ones(np.broadcast(r, dists[0]).shape)
    # Clamp to [-r, r]: beyond that the region (and each complement term) no longer changes,
    # and the clamp keeps infinities out of the formulas.
    dists = [np.clip(d, -r, r) for d in dists]
    by_count = {1: _v1, 2: _v2_pos, 3: _v3_pos}
    return _signed_expansion(4.0 / 3.0 * np.pi * r**3, by_count, r, dists)


def beyond_planes_volume(r, a, b=None, c=None):
    """Part of a sphere of radius ``r`` beyond one, two or three mutually orthogonal planes.

    ``a``, ``b``, ``c`` are the signed distances of the planes from the centre: positive when
    the centre is on the inside (not beyond) at that distance, negative when the centre itself is
    beyond the plane. One plane (``b is None``): the cap of height r - a. Two planes: the edge
    term V2 (docs/formulas.md). Three planes: the corner term V3 (closed form, see the module
    docstring), with V3(0, 0, 0) = pi r^3/6. Negative distances are handled by complements.
    Distances may be +-inf (a plane at infinity).
    """
    if b is None and c is not None:
        raise ValueError("give b before c")
    r = _radius(r)
    dists = [np.asarray(x, dtype=np.float64) for x in (a, b, c) if x is not None]
    if any(np.any(np.isnan(d)) for d in dists):
        raise ValueError("distances must not be NaN")
    arrs = np.broadcast_arrays(r, *dists)
    return _out(_beyond(arrs[0], *arrs[1:]))


# --------------------------------------------------------------------------------------------
# sphere inside an axis-aligned box


def _bounds(bound, default):
    if bound is None:
        return np.full(3, default)
    if isinstance(bound, (list, tuple)):
        bound = [default if v is None else v for v in bound]
    out = np.asarray(bound, dtype=np.float64)
    if out.shape[-1:] != (3,):
        raise ValueError("box bounds must have 3 components (one per axis)")
    if np.any(np.isnan(out)):
        raise ValueError("box bounds must not be NaN (use None or +-inf for no wall)")
    return out


def _in_box_exact(center, r, lower, upper):
    """Inclusion-exclusion over {none, lower, upper}^3 (see the module docstring)."""
    # signed distances into the box, clamped to [-r, r]; shape (..., 3)
    rr = r[..., None]
    d_lo = np.clip(center - lower, -rr, rr)
    d_hi = np.clip(upper - center, -rr, rr)
    total = _beyond(r)
    for ax_set in ((0,), (1,), (2,), (0, 1), (0, 2), (1, 2), (0, 1, 2)):
        sign = -1.0 if len(ax_set) % 2 else 1.0
        for choice in range(1 << len(ax_set)):  # bit i: upper wall on ax_set[i]
            dists = [(d_hi if choice >> i & 1 else d_lo)[..., ax] for i, ax in enumerate(ax_set)]
            # terms where a plane does not cut the sphere vanish
            if not np.any(np.logical_and.reduce([d < r for d in dists])):
                continue
            total = total + sign * _beyond(r, *dists)
    return np.maximum(total, 0.0)


def _disc_beyond_two_lines_pos(rho, p, q):
    """Area of the disc of radius rho (centre 0) in x > p, y > q, for p, q >= 0."""
    rho2 = rho * rho
    yp = np.sqrt(np.maximum(rho2 - p * p, 0.0))
    xq = np.sqrt(np.maximum(rho2 - q * q, 0.0))
    a = (0.5 * rho2 * (_HALF_PI - np.arctan2(p, yp) - np.arctan2(q, xq))
         - 0.5 * (p * yp + q * xq) + p * q)
    return np.where(rho2 - p * p - q * q > 0.0, np.maximum(a, 0.0), 0.0)


def _disc_beyond_line(rho, q):
    """Area of the disc of radius rho (centre 0) in y > q, any sign of q."""
    q = np.clip(q, -rho, rho)
    s = np.sqrt(np.maximum(rho * rho - q * q, 0.0))
    return rho * rho * np.arctan2(s, q) - q * s


def _disc_in_rectangle(rho, x0, x1, y0, y1):
    """Area of the disc of radius rho (centre 0) inside [x0, x1] x [y0, y1] (offsets)."""
    by_count = {1: _disc_beyond_line, 2: _disc_beyond_two_lines_pos}
    whole = np.pi * rho * rho

    def quadrant(p, q):
        p = np.clip(p, -rho, rho)
        q = np.clip(q, -rho, rho)
        return _signed_expansion(whole, by_count, rho, [p, q])

    return quadrant(x0, y0) - quadrant(x1, y0) - quadrant(x0, y1) + quadrant(x1, y1)


def _in_box_quadrature(center, r, lower, upper, n=48):
    """Gauss-Legendre over z of the disc-slice area inside the rectangle (see module)."""
    cx, cy, cz = center[..., 0], center[..., 1], center[..., 2]
    # offsets of the x and y walls from the centre, clamped to [-r, r]
    x0 = np.clip(lower[..., 0] - cx, -r, r)
    x1 = np.clip(upper[..., 0] - cx, -r, r)
    y0 = np.clip(lower[..., 1] - cy, -r, r)
    y1 = np.clip(upper[..., 1] - cy, -r, r)
    zlo = np.clip(lower[..., 2] - cz, -r, r)
    zhi = np.clip(upper[..., 2] - cz, -r, r)
    # z offsets where the slice area is not smooth: the slice radius equals a wall distance
    # or a rectangle-corner distance
    dist = [x0, x1, y0, y1, np.hypot(x0, y0), np.hypot(x0, y1), np.hypot(x1, y0),
            np.hypot(x1, y1)]
    zb = [np.sqrt(np.maximum(r * r - d * d, 0.0)) for d in dist]
    brk = np.stack([zlo, zhi] + zb + [-z for z in zb], axis=-1)
    brk = np.sort(np.clip(brk, zlo[..., None], zhi[..., None]), axis=-1)
    za, zc = brk[..., :-1], brk[..., 1:]
    length = zc - za  # (..., m)
    t, wt = np.polynomial.legendre.leggauss(n)
    t = 0.5 * (t + 1.0)
    wt = 0.5 * wt
    # z = za + L (3t^2 - 2t^3), dz = 6 L t (1 - t) dt
    s = 3.0 * t * t - 2.0 * t**3
    ds = 6.0 * t * (1.0 - t) * wt
    z = za[..., None] + length[..., None] * s  # (..., m, n)
    ex = (Ellipsis, None, None)
    rho = np.sqrt(np.maximum(r[ex] ** 2 - z * z, 0.0))
    area = _disc_in_rectangle(rho, x0[ex], x1[ex], y0[ex], y1[ex])
    return np.maximum(np.sum(area * ds * length[..., None], axis=(-2, -1)), 0.0)


def sphere_in_box_volume(center, r, lower=None, upper=None, method="exact",
                         quadrature_points=48):
    """Volume of the sphere (``center`` (..., 3), radius ``r``) inside the box [lower, upper].

    ``lower`` and ``upper`` are length-3 sequences (or arrays broadcastable to (..., 3)); an
    entry None or -inf / +inf means there is no wall on that side, and ``lower=None``
    (``upper=None``) means no lower (upper) walls at all. ``method="exact"``: inclusion-exclusion
    over the walls (caps, edge terms V2, corner terms V3). It is exact for every configuration,
    including spheres wider than the box and centres outside it. ``method="quadrature"``:
    Gauss-Legendre over z of the closed-form area of the disc slice inside the rectangle,
    split at the points where the area is not smooth, ``quadrature_points`` nodes per piece.
    It agrees with "exact" to about 1e-12 r^3 at the default 48 nodes (1e-10 at 32) and is
    kept as an independent check. It is about 100 times slower than "exact".
    """
    r = _radius(r)
    center = np.asarray(center, dtype=np.float64)
    if center.shape[-1:] != (3,):
        raise ValueError("center must have shape (..., 3)")
    lower = _bounds(lower, -np.inf)
    upper = _bounds(upper, np.inf)
    if np.any(lower > upper):
        raise ValueError("box lower bounds must not exceed upper bounds")
    shape = np.broadcast_shapes(center.shape, lower.shape, upper.shape, r.shape + (1,))
    center = np.broadcast_to(center, shape)
    lower = np.broadcast_to(lower, shape)
    upper = np.broadcast_to(upper, shape)
    r = np.broadcast_to(r, shape[:-1])
    if method == "exact":
        return _out(_in_box_exact(center, r, lower, upper))
    if method == "quadrature":
        return _out(_in_box_quadrature(center, r, lower, upper, n=int(quadrature_points)))
    raise ValueError(f"unknown method {method!r} (use 'exact' or 'quadrature')")
