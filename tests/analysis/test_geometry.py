"""Exact volumes (granular.analysis.geometry) against closed forms, quadrature and Monte Carlo."""

import numpy as np
import pytest
from scipy import integrate

from granular.analysis import geometry as g

PI = np.pi


# --------------------------------------------------------------------------------------------
# independent reference integrations (no geometry-module code inside)


def _quad(f, lo, hi, points=()):
    """scipy quad on [lo, hi] with the given interior break points, tight tolerances."""
    if hi <= lo:
        return 0.0
    pts = sorted(p for p in set(points) if lo < p < hi)
    val, _ = integrate.quad(f, lo, hi, points=pts or None, epsabs=1e-15, epsrel=1e-12,
                            limit=400)
    return val


def nested_quad_volume(center, r, lower, upper):
    """Volume of ball(center, r) inside the box [lower, upper] (infinite bounds allowed) by
    nested scipy quad: over z, over y, of the exact x-chord length inside [x0, x1]."""
    cx, cy, cz = map(float, center)
    x0, y0, z0 = (max(float(v), c - r) for v, c in zip(lower, center))
    x1, y1, z1 = (min(float(v), c + r) for v, c in zip(upper, center))
    if x1 <= x0 or y1 <= y0 or z1 <= z0:
        return 0.0
    dx = [x0 - cx, x1 - cx]
    dy = [y0 - cy, y1 - cy]

    def chord(y, rho2):
        s = np.sqrt(max(rho2 - (y - cy) ** 2, 0.0))
        return max(0.0, min(x1, cx + s) - max(x0, cx - s))

    def slice_area(z):
        rho2 = r * r - (z - cz) ** 2
        if rho2 <= 0.0:
            return 0.0
        rho = np.sqrt(rho2)
        ya, yb = max(y0, cy - rho), min(y1, cy + rho)
        pts = [cy + sgn * np.sqrt(rho2 - d * d) for d in dx if d * d < rho2 for sgn in (-1, 1)]
        return _quad(lambda y: chord(y, rho2), ya, yb, pts)

    dists = [abs(d) for d in dx + dy] + [np.hypot(a, b) for a in dx for b in dy]
    zpts = [cz + sgn * np.sqrt(r * r - d * d) for d in dists if d < r for sgn in (-1, 1)]
    return _quad(slice_area, z0, z1, zpts)


def beyond_quad(r, *dists):
    """Part of ball(0, r) in {x > a, y > b, z > c} (as many planes as distances given)."""
    lower = list(dists) + [-np.inf] * (3 - len(dists))
    return nested_quad_volume((0.0, 0.0, 0.0), r, lower, (np.inf,) * 3)


# --------------------------------------------------------------------------------------------
# seeded Monte Carlo sample: 2e6 uniform points in the cube [-1, 1]^3, kept inside the unit ball

N_MC = 2_000_000


@pytest.fixture(scope="module")
def unit_ball_points():
    """Points of a seeded uniform sample of [-1, 1]^3 that fall in the unit ball."""
    u = np.random.default_rng(20240611).uniform(-1.0, 1.0, size=(N_MC, 3))
    return u[np.einsum("ij,ij->i", u, u) < 1.0]


def mc_estimate(inside_count, r):
    """Volume estimate and its standard error from hits among N_MC cube samples of side 2r."""
    p = inside_count / N_MC
    cube = 8.0 * r**3
    return cube * p, cube * np.sqrt(p * (1.0 - p) / N_MC)


# --------------------------------------------------------------------------------------------
# spheres and caps


def test_sphere_volume_values():
    """sphere_volume is 4/3 pi r^3 for scalars and arrays."""
    r = np.array([0.0, 0.03, 1.0, 2.5])
    np.testing.assert_allclose(g.sphere_volume(r), 4.0 / 3.0 * PI * r**3, rtol=1e-15)
    assert g.sphere_volume(0.03) == pytest.approx(4.0 / 3.0 * PI * 0.03**3, rel=1e-15)


@pytest.mark.parametrize("r", [1.0, 0.035])
def test_cap_against_disc_integral(r):
    """cap_volume equals the integral of the disc areas pi (r^2 - x^2) over the cap."""
    for t in np.linspace(0.0, 2.0 * r, 17):
        ref = _quad(lambda x: PI * (r * r - x * x), r - t, r)
        assert g.cap_volume(r, t) == pytest.approx(ref, rel=1e-12, abs=1e-16 * r**3)


def test_cap_clipping_and_landmarks():
    """cap_volume is 0 for t <= 0, the whole sphere for t >= 2r and half of it at t = r."""
    r = 0.7
    whole = 4.0 / 3.0 * PI * r**3
    np.testing.assert_array_equal(g.cap_volume(r, [-1.0, -1e-12, 0.0]), 0.0)
    np.testing.assert_allclose(g.cap_volume(r, [2 * r, 2 * r + 1e-9, 10.0]), whole, rtol=1e-15)
    assert g.cap_volume(r, r) == pytest.approx(whole / 2, rel=1e-15)
    t = np.linspace(0.0, 2 * r, 101)
    assert np.all(np.diff(g.cap_volume(r, t)) > 0)


# --------------------------------------------------------------------------------------------
# lenses


def lens_by_caps(r1, r2, d):
    """Lens as the sum of the two caps cut by the radical plane (an independent closed form)."""
    x = (d * d + r1 * r1 - r2 * r2) / (2 * d)  # radical plane from centre 1
    h1, h2 = r1 - x, r2 - (d - x)
    return PI * h1**2 * (3 * r1 - h1) / 3 + PI * h2**2 * (3 * r2 - h2) / 3


def lens_quad(r1, r2, d):
    """Lens by quad of the area pi min(rho1^2, rho2^2) of the coaxial disc slices."""
    lo, hi = max(-r1, d - r2), min(r1, d + r2)
    if hi <= lo:
        return 0.0
    def f(x):
        return PI * max(0.0, min(r1 * r1 - x * x, r2 * r2 - (x - d) ** 2))
    pts = [(d * d + r1 * r1 - r2 * r2) / (2 * d)] if d > 0 else []
    return _quad(f, lo, hi, pts)


@pytest.mark.parametrize("r1,r2", [(1.0, 1.0), (1.0, 0.6), (0.03, 0.035), (0.2, 1.3)])
def test_lens_against_caps_and_quadrature(r1, r2):
    """lens_volume matches the two-cap closed form and quad of disc slices (rel < 1e-9)."""
    dmin, dmax = abs(r1 - r2), r1 + r2
    ds = np.concatenate([np.linspace(dmin, dmax, 23)[1:-1],
                         [dmax * (1 - 1e-6), dmin + 1e-6 * dmax if dmin > 0 else 1e-6 * dmax]])
    v = g.lens_volume(r1, r2, ds)
    for d, vd in zip(ds, v):
        assert vd == pytest.approx(lens_by_caps(r1, r2, d), rel=1e-9)
        assert vd == pytest.approx(lens_quad(r1, r2, d), rel=1e-9)


def test_lens_special_separations():
    """Lens: d = 0 and nested spheres give the smaller sphere, tangency gives 0, apart gives 0."""
    small = 4.0 / 3.0 * PI * 0.4**3
    assert g.lens_volume(1.0, 0.4, 0.0) == pytest.approx(small, rel=1e-15)
    assert g.lens_volume(0.4, 1.0, 0.3) == pytest.approx(small, rel=1e-15)
    assert g.lens_volume(1.0, 0.4, 0.6) == pytest.approx(small, rel=1e-15)  # internal tangency
    assert g.lens_volume(1.0, 1.0, 0.0) == pytest.approx(4.0 / 3.0 * PI, rel=1e-15)
    assert g.lens_volume(1.0, 0.4, 1.4) == 0.0
    assert g.lens_volume(1.0, 0.4, 3.0) == 0.0
    # continuity at internal tangency
    assert g.lens_volume(1.0, 0.4, 0.6 + 1e-9) == pytest.approx(small, rel=1e-7)


@pytest.mark.parametrize("eps", [1e-3, 1e-5, 1e-7])
def test_lens_near_contact_asymptote(eps):
    """Lens at d = r1 + r2 - eps tends to pi eps^2 r1 r2/(r1 + r2) (relative deviation O(eps))."""
    r1, r2 = 1.0, 0.6
    v = g.lens_volume(r1, r2, r1 + r2 - eps)
    assert v > 0
    assert v / (PI * eps**2 * r1 * r2 / (r1 + r2)) == pytest.approx(1.0, abs=2 * eps)


def test_lens_symmetry_and_equal_spheres():
    """lens(r1, r2, d) == lens(r2, r1, d), and two equal spheres at d = r give 5/12 pi r^3."""
    rng = np.random.default_rng(3)
    r1, r2 = rng.uniform(0.1, 1.0, (2, 200))
    d = rng.uniform(0.0, 2.0, 200)
    np.testing.assert_allclose(g.lens_volume(r1, r2, d), g.lens_volume(r2, r1, d), rtol=1e-13,
                               atol=1e-16)
    for r in (1.0, 0.03):
        assert g.lens_volume(r, r, r) == pytest.approx(5.0 / 12.0 * PI * r**3, rel=1e-14)


# --------------------------------------------------------------------------------------------
# beyond one, two, three orthogonal planes

R = 1.0
ONE_PLANE = [-0.7, -0.2, 0.0, 0.3, 0.8]
TWO_PLANES = [(0.0, 0.0), (0.3, 0.5), (-0.4, 0.2), (0.6, -0.1), (-0.3, -0.6), (0.6, 0.7)]
THREE_PLANES = [(0.0, 0.0, 0.0), (0.2, 0.3, 0.4), (-0.3, 0.2, 0.1), (0.1, -0.5, 0.4),
                (-0.5, -0.2, 0.4), (-0.2, -0.3, -0.4), (0.5, 0.5, 0.5), (0.0, 0.45, 0.0)]


@pytest.mark.parametrize("dists", [(a,) for a in ONE_PLANE] + TWO_PLANES + THREE_PLANES)
def test_beyond_planes_monte_carlo(dists, unit_ball_points):
    """beyond_planes_volume agrees with a seeded 2e6-point Monte Carlo estimate within 4 sigma."""
    p = unit_ball_points
    hit = np.ones(len(p), dtype=bool)
    for k, d in enumerate(dists):
        hit &= p[:, k] > d
    est, sigma = mc_estimate(np.count_nonzero(hit), R)
    exact = g.beyond_planes_volume(R, *dists)
    assert sigma > 0
    assert abs(exact - est) < 4 * sigma


@pytest.mark.parametrize("r", [1.0, 0.035])
@pytest.mark.parametrize("dists", [(a,) for a in ONE_PLANE] + TWO_PLANES + THREE_PLANES
                         + [(0.0, 0.9, 0.0), (0.05, 0.1, -0.9), (-0.95, 0.3), (0.001, 0.6, 0.7)])
def test_beyond_planes_against_quadrature(r, dists):
    """Closed forms (cap, V2, V3, their complements) match nested quad to rel. error < 1e-9."""
    scaled = tuple(r * d for d in dists)
    ref = beyond_quad(r, *scaled)
    assert ref > 0
    assert abs(g.beyond_planes_volume(r, *scaled) - ref) < 1e-9 * ref


def test_beyond_planes_through_centre():
    """V2(0, 0) is a quarter sphere, pi R^3/3, and V3(0, 0, 0) an eighth, pi R^3/6."""
    for r in (1.0, 0.03, 2.0):
        assert g.beyond_planes_volume(r, 0.0, 0.0) == pytest.approx(PI * r**3 / 3, rel=1e-14)
        assert g.beyond_planes_volume(r, 0.0, 0.0, 0.0) == pytest.approx(PI * r**3 / 6,
                                                                         rel=1e-14)
        assert g.beyond_planes_volume(r, 0.0) == pytest.approx(2 * PI * r**3 / 3, rel=1e-14)


def test_beyond_planes_empty_regions():
    """V2 = 0 for a^2 + b^2 >= R^2 and V3 = 0 for a^2 + b^2 + c^2 >= R^2 (a, b, c >= 0)."""
    r = 1.5
    for a, b in [(1.0, 0.0), (0.0, 1.0), (0.6, 0.8), (0.8, 0.8), (2.0, 3.0)]:
        assert g.beyond_planes_volume(r, r * a, r * b) == 0.0
    for a, b, c in [(1.0, 0.0, 0.0), (0.6, 0.0, 0.8), (0.9, 0.9, 0.9), (0.0, 1.0, 1e-3)]:
        assert g.beyond_planes_volume(r, r * a, r * b, r * c) == 0.0
    # on the boundary sphere up to rounding of a^2 + b^2 + c^2: rounding-level volume
    assert abs(g.beyond_planes_volume(r, 0.48 * r, 0.64 * r, 0.6 * r)) < 1e-14 * r**3
    # whole sphere beyond planes that lie beyond the sphere on its far side
    whole = 4.0 / 3.0 * PI * r**3
    assert g.beyond_planes_volume(r, -r, -2 * r) == pytest.approx(whole, rel=1e-14)
    assert g.beyond_planes_volume(r, -r, -r, -np.inf) == pytest.approx(whole, rel=1e-14)


def test_beyond_planes_continuity():
    """V2 and V3 vanish continuously at the empty boundary, and have no jump where a distance
    changes sign (where the complement branches take over)."""
    r = 1.0
    eps = np.array([1e-2, 1e-3, 1e-4, 1e-5])
    v2 = g.beyond_planes_volume(r, 0.6 * (1 - eps), 0.8 * (1 - eps))
    assert np.all(v2 > 0) and np.all(np.diff(v2) < 0) and v2[-1] < 1e-10
    v3 = g.beyond_planes_volume(r, 0.48 * (1 - eps), 0.64 * (1 - eps), 0.6 * (1 - eps))
    assert np.all(v3 > 0) and np.all(np.diff(v3) < 0) and v3[-1] < 1e-10
    h = 1e-9
    base3 = [0.3, 0.2, 0.4]
    for k in range(3):
        plus, minus = list(base3), list(base3)
        plus[k], minus[k] = h, -h
        vp, vm = g.beyond_planes_volume(r, *plus), g.beyond_planes_volume(r, *minus)
        assert 0 < vm - vp < 4 * h  # increases with the region, by about (area of face) * 2h
    for k in range(2):
        plus, minus = [0.3, 0.5], [0.3, 0.5]
        plus[k], minus[k] = h, -h
        vp, vm = g.beyond_planes_volume(r, *plus), g.beyond_planes_volume(r, *minus)
        assert 0 < vm - vp < 4 * h


def test_corner_at_zero_height_is_half_edge():
    """V3(a, b, 0) = V2(a, b)/2 by the mirror symmetry z -> -z (two independent formulas)."""
    rng = np.random.default_rng(5)
    a, b = rng.uniform(-0.9, 0.9, (2, 300))
    r = rng.uniform(0.5, 1.5, 300)
    np.testing.assert_allclose(g.beyond_planes_volume(r, a, b, 0.0),
                               g.beyond_planes_volume(r, a, b) / 2, rtol=1e-11, atol=1e-15)


def test_beyond_planes_broadcasting():
    """beyond_planes_volume broadcasts its arguments and matches element-wise scalar calls."""
    r = np.array([[0.5], [1.0]])
    a = np.array([-0.3, 0.0, 0.2])
    v = g.beyond_planes_volume(r, a, 0.1, -0.2)
    assert v.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            assert v[i, j] == g.beyond_planes_volume(float(r[i, 0]), float(a[j]), 0.1, -0.2)


# --------------------------------------------------------------------------------------------
# sphere inside a box

LO = np.array([0.0, 0.0, 0.0])
HI = np.array([1.0, 0.8, 1.2])


@pytest.mark.parametrize("method", ["exact", "quadrature"])
def test_box_landmarks(method):
    """Inside the box: the full sphere deep inside, half on a face, a quarter on an edge, an
    eighth on a corner, 0 far outside; also with missing walls."""
    r = 0.1
    whole = 4.0 / 3.0 * PI * r**3
    cases = [((0.5, 0.4, 0.6), 1.0), ((0.0, 0.4, 0.6), 0.5), ((0.5, 0.8, 0.6), 0.5),
             ((1.0, 0.4, 0.0), 0.25), ((0.5, 0.8, 1.2), 0.25), ((0.0, 0.0, 0.0), 0.125),
             ((1.0, 0.8, 1.2), 0.125), ((1.0, 0.0, 1.2), 0.125), ((2.0, 0.4, 0.6), 0.0),
             ((-r, 0.4, 0.6), 0.0)]
    for c, frac in cases:
        v = g.sphere_in_box_volume(c, r, LO, HI, method=method)
        assert v == pytest.approx(frac * whole, rel=1e-10, abs=1e-14 * whole)
    # walls given by None / inf
    assert g.sphere_in_box_volume((0, 0, 0), r, [0.0, None, None], None,
                                  method=method) == pytest.approx(whole / 2, rel=1e-10)
    assert g.sphere_in_box_volume((0, 0, 0), r, [0.0, -np.inf, 0.0], [np.inf, 0.0, None],
                                  method=method) == pytest.approx(whole / 8, rel=1e-10)
    assert g.sphere_in_box_volume((5, 5, 5), r, method=method) == pytest.approx(whole,
                                                                                rel=1e-12)


def test_box_random_spheres_monte_carlo(unit_ball_points):
    """Random spheres crossing walls, edges and corners agree with Monte Carlo within 4 sigma."""
    rng = np.random.default_rng(11)
    centres = rng.uniform(-0.1, 1.1, (8, 3)) * HI
    radii = rng.uniform(0.15, 0.5, 8)
    exact = g.sphere_in_box_volume(centres, radii, LO, HI)
    for c, r, v in zip(centres, radii, exact):
        p = c + r * unit_ball_points
        hit = np.all((p > LO) & (p < HI), axis=1)
        est, sigma = mc_estimate(np.count_nonzero(hit), r)
        assert 0 < v < 4.0 / 3.0 * PI * r**3
        assert abs(v - est) < 4 * sigma


WIDE = [((0.5, 0.4, 0.6), 0.7), ((0.5, 0.4, 0.6), 2.0), ((0.1, 0.7, 0.3), 0.9),
        ((-0.2, 0.4, 1.3), 1.1), ((0.5, 0.4, -0.3), 0.85)]


@pytest.mark.parametrize("c,r", WIDE)
def test_box_wide_spheres_against_nested_quad(c, r):
    """Spheres wider than the box (both walls of an axis crossed): both methods match nested
    scipy quad to rel. error < 1e-9."""
    ref = nested_quad_volume(c, r, LO, HI)
    assert ref > 0
    for method in ("exact", "quadrature"):
        assert abs(g.sphere_in_box_volume(c, r, LO, HI, method=method) - ref) < 1e-9 * ref


def test_box_wide_sphere_monte_carlo(unit_ball_points):
    """A sphere crossing both walls on every axis agrees with Monte Carlo within 4 sigma."""
    c, r = np.array([0.45, 0.35, 0.7]), 0.75
    p = c + r * unit_ball_points
    est, sigma = mc_estimate(np.count_nonzero(np.all((p > LO) & (p < HI), axis=1)), r)
    assert abs(g.sphere_in_box_volume(c, r, LO, HI) - est) < 4 * sigma


def test_box_exact_and_quadrature_agree():
    """Inclusion-exclusion and the slice quadrature agree (|diff| < 1e-10 r^3) on random
    spheres: inside, crossing one or both walls per axis, centres outside, one-sided walls."""
    rng = np.random.default_rng(7)
    n = 400
    centres = rng.uniform(-0.6, 1.6, (n, 3)) * HI
    radii = rng.uniform(0.02, 1.5, n)
    for lo, hi in [(LO, HI), ([0.0, None, -np.inf], [1.0, 0.8, None])]:
        e = g.sphere_in_box_volume(centres, radii, lo, hi)
        q = g.sphere_in_box_volume(centres, radii, lo, hi, method="quadrature")
        assert np.max(np.abs(e - q) / radii**3) < 1e-10
        assert np.all(e <= 4.0 / 3.0 * PI * radii**3 * (1 + 1e-12))
        assert np.any(e == 0) and np.any((e > 0) & (e < 4.0 / 3.0 * PI * radii**3 * 0.99))


def test_box_vectorised_matches_scalar():
    """Calls over arrays of centres (with broadcast radii) equal the scalar calls."""
    rng = np.random.default_rng(9)
    centres = rng.uniform(-0.2, 1.2, (5, 4, 3)) * HI
    radii = rng.uniform(0.05, 0.9, (5, 4))
    for method in ("exact", "quadrature"):
        v = g.sphere_in_box_volume(centres, radii, LO, HI, method=method)
        assert v.shape == (5, 4)
        for idx in np.ndindex(5, 4):
            s = g.sphere_in_box_volume(centres[idx], float(radii[idx]), LO, HI, method=method)
            assert v[idx] == pytest.approx(s, rel=1e-13, abs=1e-17)
    v1 = g.sphere_in_box_volume(centres, 0.3, LO, HI)
    assert v1.shape == (5, 4)
    assert v1[2, 1] == g.sphere_in_box_volume(centres[2, 1], 0.3, LO, HI)


def test_box_rejects_bad_input():
    """Inverted boxes, negative radii and unknown methods raise ValueError."""
    with pytest.raises(ValueError):
        g.sphere_in_box_volume((0, 0, 0), 1.0, [1, 0, 0], [0, 1, 1])
    with pytest.raises(ValueError):
        g.sphere_in_box_volume((0, 0, 0), -1.0, LO, HI)
    with pytest.raises(ValueError):
        g.sphere_in_box_volume((0, 0, 0), 1.0, LO, HI, method="mc")
