"""granular.analysis.field: cubic-spline stress field on a grid and
principal stresses/directions."""

import numpy as np
import pytest
import xarray as xr
from scipy.spatial.transform import Rotation

from granular.analysis import field
from granular.io import datasets

BOX = (0.0, 0.7), (0.0, 0.6), (0.0, 1.1)


def _lattice(rng, n, lo, hi):
    """Non-uniform lattice of ``n`` centres strictly inside (lo, hi): cell centres of ``n``
    equal cells, each jittered by up to a quarter cell (like spheres clear of the walls)."""
    h = (hi - lo) / n
    return lo + h * (np.arange(n) + 0.5 + rng.uniform(-0.25, 0.25, size=n))


def _poly(coef, x, y, z):
    """sum_abc coef[a,b,c,...] x^a y^b z^c on the tensor grid of x, y, z."""
    px = np.vander(x, coef.shape[0], increasing=True)
    py = np.vander(y, coef.shape[1], increasing=True)
    pz = np.vander(z, coef.shape[2], increasing=True)
    return np.einsum("xa,yb,zc,abc...->xyz...", px, py, pz, coef)


def _rel_err(got, want):
    return np.max(np.abs(got - want)) / np.max(np.abs(want))


def _grid():
    return field.grid_for_box(*zip(*BOX), 0.05)


@pytest.mark.parametrize("trailing", [(), (3, 3)])
def test_cubic_polynomial_reproduced_inside_and_outside_lattice(trailing):
    """A random tricubic polynomial (scalar or 3x3 tensor) on a non-uniform lattice is
    reproduced to 1e-9 on a finer wall-to-wall grid, extrapolated points included."""
    rng = np.random.default_rng(20070101)
    lx, ly, lz = (_lattice(rng, n, *b) for n, b in zip((6, 5, 4), BOX))
    coef = rng.normal(size=(4, 4, 4) + trailing)
    gx, gy, gz = _grid()
    assert gx[0] < lx[0] and gx[-1] > lx[-1] and gz[0] < lz[0] and gz[-1] > lz[-1]
    got = field.interpolate(lx, ly, lz, _poly(coef, lx, ly, lz), gx, gy, gz)
    assert got.shape == (gx.size, gy.size, gz.size) + trailing
    want = _poly(coef, gx, gy, gz)
    assert _rel_err(got, want) < 1e-9
    outside = ((gx < lx[0]) | (gx > lx[-1]))
    assert _rel_err(got[outside], want[outside]) < 1e-9


def test_quartic_is_not_reproduced():
    """The spline is cubic, not exact for every smooth field: an x^4 term leaves an error
    (guards against a test polynomial that any interpolant would pass)."""
    rng = np.random.default_rng(3)
    lx, ly, lz = (_lattice(rng, n, *b) for n, b in zip((6, 5, 4), BOX))
    coef = np.zeros((5, 1, 1))
    coef[4, 0, 0] = 1.0
    gx, gy, gz = _grid()
    got = field.interpolate(lx, ly, lz, _poly(coef, lx, ly, lz), gx, gy, gz)
    assert _rel_err(got, _poly(coef, gx, gy, gz)) > 1e-4


def test_lattice_values_reproduced_at_nodes():
    """At the lattice points the interpolant equals the given (arbitrary) values."""
    rng = np.random.default_rng(11)
    lx, ly, lz = (_lattice(rng, n, *b) for n, b in zip((5, 4, 7), BOX))
    values = rng.normal(size=(5, 4, 7, 3, 3))
    got = field.interpolate(lx, ly, lz, values, lx, ly, lz)
    np.testing.assert_allclose(got, values, rtol=0, atol=1e-12)


def test_single_point_axis_is_constant_along_it():
    """A lattice axis with one point gives a field constant along that axis, equal to the
    2-D spline of the other two axes (a bicubic is reproduced)."""
    rng = np.random.default_rng(5)
    lx, lz = _lattice(rng, 5, *BOX[0]), _lattice(rng, 4, *BOX[2])
    ly = np.array([0.3])
    coef = rng.normal(size=(4, 1, 4, 3, 3))
    gx, gy, gz = _grid()
    got = field.interpolate(lx, ly, lz, _poly(coef, lx, ly, lz), gx, gy, gz)
    assert got.shape == (gx.size, gy.size, gz.size, 3, 3)
    np.testing.assert_array_equal(got, np.broadcast_to(got[:, :1], got.shape))
    assert _rel_err(got, _poly(coef, gx, gy, gz)) < 1e-9


@pytest.mark.parametrize("n, degree", [(2, 1), (3, 2)])
def test_short_axis_reproduces_its_degree(n, degree):
    """An axis with 2 (3) lattice points reproduces a linear (quadratic) dependence on it
    exactly, extrapolation included, while the other axes stay cubic."""
    rng = np.random.default_rng(17 + n)
    lx, lz = _lattice(rng, 5, *BOX[0]), _lattice(rng, 4, *BOX[2])
    ly = _lattice(rng, n, *BOX[1])
    coef = rng.normal(size=(4, degree + 1, 4))
    gx, gy, gz = _grid()
    assert gy[0] < ly[0] and gy[-1] > ly[-1]
    got = field.interpolate(lx, ly, lz, _poly(coef, lx, ly, lz), gx, gy, gz)
    want = _poly(coef, gx, gy, gz)
    assert _rel_err(got, want) < 1e-9
    # one degree more along that axis is not reproduced: the degree really is n - 1
    coef_up = np.zeros((1, degree + 2, 1))
    coef_up[0, -1, 0] = 1.0
    got_up = field.interpolate(lx, ly, lz, _poly(coef_up, lx, ly, lz), gx, gy, gz)
    assert _rel_err(got_up, _poly(coef_up, gx, gy, gz)) > 1e-4


def test_interpolate_rejects_bad_input():
    """Wrong value shape, a non-increasing lattice and non-finite values are refused."""
    lx, ly, lz = np.array([0.1, 0.2]), np.array([0.1, 0.3]), np.array([0.2, 0.4, 0.6])
    g = np.linspace(0, 1, 3)
    ok = np.zeros((2, 2, 3, 3, 3))
    with pytest.raises(ValueError, match="shape"):
        field.interpolate(lx, ly, lz, ok[:, :, :2], g, g, g)
    with pytest.raises(ValueError, match="increasing"):
        field.interpolate(lx[::-1], ly, lz, ok, g, g, g)
    bad = ok.copy()
    bad[0, 0, 0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        field.interpolate(lx, ly, lz, bad, g, g, g)


def _sign_rule_holds(vectors):
    """Each column's first component of (near-)largest magnitude is positive."""
    mag = np.abs(vectors)
    tied = mag >= mag.max(axis=-2, keepdims=True) - field.SIGN_TIE_TOL
    pick = np.argmax(tied, axis=-2)[..., None, :]
    return bool(np.all(np.take_along_axis(vectors, pick, axis=-2) > 0))


def test_principal_of_rotated_diagonal_tensor():
    """diag(-3,-1,-2) rotated by R: values (-3,-2,-1), directions R's columns up to sign,
    unit, reconstructing the tensor, with the sign rule."""
    R = Rotation.random(None, np.random.default_rng(42)).as_matrix()
    t = R @ np.diag([-3.0, -1.0, -2.0]) @ R.T
    values, vectors = field.principal(t)
    np.testing.assert_allclose(values, [-3.0, -2.0, -1.0], rtol=0, atol=1e-12)
    dots = np.abs(np.sum(vectors * R[:, [0, 2, 1]], axis=0))
    np.testing.assert_allclose(dots, 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(vectors.T @ vectors, np.eye(3), rtol=0, atol=1e-12)
    np.testing.assert_allclose(vectors @ np.diag(values) @ vectors.T, t, rtol=0, atol=1e-12)
    assert _sign_rule_holds(vectors)


def test_principal_order_is_most_compressive_first():
    """Values come out ascending (most negative first) whatever the input order, and the
    direction of principal 1 is the axis of the largest compression."""
    t = np.diag([-1.0, -5.0, 2.0])
    values, vectors = field.principal(t)
    np.testing.assert_array_equal(values, [-5.0, -1.0, 2.0])
    np.testing.assert_allclose(vectors, np.eye(3)[:, [1, 0, 2]], atol=1e-15)


def test_principal_sign_rule_is_applied_and_deterministic():
    """Over many random tensors (where raw eigh gives some negative largest components) every
    returned direction has its largest component positive; exact ties pick the first."""
    rng = np.random.default_rng(8)
    a = rng.normal(size=(200, 3, 3))
    sym = 0.5 * (a + np.swapaxes(a, -1, -2))
    _, raw = np.linalg.eigh(sym)
    assert not _sign_rule_holds(raw)  # the rule is not a free by-product of eigh
    values, vectors = field.principal(sym)
    assert _sign_rule_holds(vectors)
    big = np.take_along_axis(vectors, np.argmax(np.abs(vectors), axis=-2)[:, None, :], axis=-2)
    assert np.all(big > 0)
    np.testing.assert_allclose(np.abs(np.sum(vectors * raw, axis=-2)), 1.0, atol=1e-12)
    s = 1 / np.sqrt(2)
    q = np.array([[s, -s, 0.0], [s, s, 0.0], [0.0, 0.0, -1.0]])  # columns (1,1,0), (-1,1,0), -z
    tie_values, tie_vectors = field.principal(q @ np.diag([-4.0, -2.0, -1.0]) @ q.T)
    np.testing.assert_allclose(tie_values, [-4.0, -2.0, -1.0], atol=1e-12)
    want = np.array([[s, s, 0.0], [s, -s, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(tie_vectors, want, atol=1e-12)


def test_principal_broadcasts_over_leading_dims():
    """An array (4, 5, 2, 3, 3) of tensors gives the same as decomposing each one alone."""
    rng = np.random.default_rng(9)
    a = rng.normal(size=(4, 5, 2, 3, 3))
    t = a + np.swapaxes(a, -1, -2)
    values, vectors = field.principal(t)
    assert values.shape == (4, 5, 2, 3) and vectors.shape == (4, 5, 2, 3, 3)
    for idx in np.ndindex(4, 5, 2):
        v1, d1 = field.principal(t[idx])
        np.testing.assert_array_equal(values[idx], v1)
        np.testing.assert_array_equal(vectors[idx], d1)
    assert np.all(np.diff(values, axis=-1) >= 0)
    recon = np.einsum("...ik,...k,...jk->...ij", vectors, values, vectors)
    np.testing.assert_allclose(recon, t, atol=1e-12)


def test_principal_uses_symmetric_part():
    """Adding an antisymmetric part changes nothing: the axes are those of 0.5 (s + s^T)."""
    R = Rotation.random(None, np.random.default_rng(1)).as_matrix()
    t = R @ np.diag([-3.0, -1.0, -2.0]) @ R.T
    w = np.array([[0.0, 0.2, -0.1], [-0.2, 0.0, 0.3], [0.1, -0.3, 0.0]])
    v_sym, d_sym = field.principal(t)
    v_asym, d_asym = field.principal(t + w)
    np.testing.assert_allclose(v_asym, v_sym, atol=1e-12)
    np.testing.assert_allclose(d_asym, d_sym, atol=1e-12)
    np.testing.assert_allclose(v_asym, [-3.0, -2.0, -1.0], atol=1e-12)


def test_principal_non_finite_tensor_gives_nan_only_there():
    """A tensor with a NaN gives NaN values/directions; its neighbours are unaffected."""
    t = np.stack([np.diag([-1.0, -2.0, -3.0])] * 3)
    t[1, 0, 1] = np.nan
    values, vectors = field.principal(t)
    assert np.all(np.isnan(values[1])) and np.all(np.isnan(vectors[1]))
    np.testing.assert_array_equal(values[[0, 2]], [[-3.0, -2.0, -1.0]] * 2)
    with pytest.raises(ValueError, match="3, 3"):
        field.principal(np.zeros((4, 3)))


def test_field_dataset_contract(tmp_path):
    """field_dataset (of stress_field) has the contract's dims, coords, units and long_name,
    its principal variables agree with principal(stress), and it round-trips through netCDF."""
    rng = np.random.default_rng(12)
    lx, ly, lz = (_lattice(rng, n, *b) for n, b in zip((4, 3, 5), BOX))
    a = rng.normal(size=(4, 3, 5, 3, 3)) * 1e3
    stress_lattice = a + np.swapaxes(a, -1, -2)
    gx, gy, gz = field.grid_for_box(*zip(*BOX), 0.1)
    ds = datasets.field_dataset(field.stress_field(lx, ly, lz, stress_lattice, gx, gy, gz))
    assert ds["stress"].dims == ("x", "y", "z", "i", "j")
    assert ds["principal_stress"].dims == ("x", "y", "z", "principal")
    assert ds["principal_direction"].dims == ("x", "y", "z", "i", "principal")
    assert dict(ds.sizes) == {"x": gx.size, "y": gy.size, "z": gz.size, "i": 3, "j": 3,
                              "principal": 3}
    for name, c in zip("xyz", (gx, gy, gz)):
        np.testing.assert_array_equal(ds[name].values, c)
        assert ds[name].attrs["units"] == "m" and ds[name].attrs["long_name"]
    assert list(ds["i"].values) == ["x", "y", "z"] == list(ds["j"].values)
    assert list(ds["principal"].values) == [1, 2, 3]
    units = {"stress": "Pa", "principal_stress": "Pa", "principal_direction": "1"}
    assert set(ds.data_vars) == set(units)
    for name, unit in units.items():
        assert ds[name].attrs["units"] == unit
        assert isinstance(ds[name].attrs["long_name"], str) and ds[name].attrs["long_name"]
    np.testing.assert_array_equal(
        ds["stress"].values, field.interpolate(lx, ly, lz, stress_lattice, gx, gy, gz))
    values, vectors = field.principal(ds["stress"].values)
    np.testing.assert_array_equal(ds["principal_stress"].values, values)
    np.testing.assert_array_equal(ds["principal_direction"].values, vectors)
    sigma_1 = ds["principal_stress"].sel(principal=1)
    assert np.all(sigma_1 <= ds["principal_stress"].sel(principal=3))
    path = tmp_path / "field.nc"
    ds.to_netcdf(path)
    with xr.open_dataset(path) as back:
        np.testing.assert_array_equal(back["stress"].values, ds["stress"].values)
        assert back["principal_direction"].attrs["units"] == "1"


def test_stress_field_refuses_a_lattice_without_tensors():
    """stress_field needs one 3 x 3 tensor per lattice point."""
    axes = (np.arange(2.0), np.arange(2.0), np.arange(2.0))
    with pytest.raises(ValueError, match="3, 3"):
        field.stress_field(*axes, np.zeros((2, 2, 2, 3)), *axes)


def test_grid_for_box_wall_to_wall():
    """Grid axes run from wall to wall inclusive with n = max(2, round(extent/h) + 1)."""
    gx, gy, gz = field.grid_for_box([0.0, 0.0, 0.0], [0.7, 0.6, 1.1], 0.02)
    assert (gx.size, gy.size, gz.size) == (36, 31, 56)
    for g, hi in zip((gx, gy, gz), (0.7, 0.6, 1.1)):
        assert g[0] == 0.0 and g[-1] == hi
        np.testing.assert_allclose(np.diff(g), hi / (g.size - 1), rtol=1e-12)
    (tiny,) = field.grid_for_box([0.2], [0.21], 0.5)
    np.testing.assert_array_equal(tiny, [0.2, 0.21])
    per_axis = field.grid_for_box([0, 0], [1.0, 1.0], [0.25, 0.5])
    assert [g.size for g in per_axis] == [5, 3]
    with pytest.raises(ValueError):
        field.grid_for_box([0.0], [0.0], 0.1)
    with pytest.raises(ValueError):
        field.grid_for_box([0.0], [1.0], 0.0)


# ---------------------------------------------------------------- what a field shows


def _field_of(stress, x, y, z):
    values, directions = field.principal(stress)
    return {"x": x, "y": y, "z": z, "stress": stress, "principal_stress": values,
            "principal_direction": directions}


def test_field_quantities_of_a_hydrostatic_column():
    """σ33 = -ρg(H - z) + s0 with weaker lateral stresses: the mid-section mean is that of the
    linear profile, the slope ρg, no roughness about the row means, σ1 vertical."""
    x, y, z = np.linspace(0, 0.7, 8), np.linspace(0, 0.6, 7), np.linspace(0, 1.1, 12)
    rho_g, height = 8000.0, 1.1
    s = np.zeros((8, 7, 12, 3, 3))
    s[..., 2, 2] = -rho_g * (height - z) - 50.0
    s[..., 0, 0] = s[..., 1, 1] = 0.4 * s[..., 2, 2]
    q = field.field_quantities(_field_of(s, x, y, z))
    assert q["field_sigma33_mean"] == pytest.approx(-rho_g * height / 2 - 50.0, rel=1e-12)
    assert q["field_sigma33_gradient"] == pytest.approx(rho_g, rel=1e-12)
    assert q["field_sigma33_roughness"] == pytest.approx(0.0, abs=1e-9)
    assert q["field_sigma1_tilt"] == pytest.approx(0.0, abs=1e-6)


def test_field_quantities_see_a_tilted_sigma1_and_lateral_roughness():
    """σ1 turned by 30° from the vertical about y everywhere gives a tilt of 30°; a σ33 that
    alternates along x by ±a gives an RMS about the row means of a (mean and slope as before)."""
    x, y, z = np.linspace(0, 0.7, 8), np.linspace(0, 0.6, 7), np.linspace(0, 1.1, 12)
    rot = Rotation.from_euler("y", 30, degrees=True).as_matrix()
    s = np.broadcast_to(rot @ np.diag([-100.0, -200.0, -1000.0]) @ rot.T, (8, 7, 12, 3, 3))
    assert field.field_quantities(_field_of(s.copy(), x, y, z))["field_sigma1_tilt"] == \
        pytest.approx(30.0, abs=1e-9)
    s = np.zeros((8, 7, 12, 3, 3))
    s[..., 0, 0] = s[..., 1, 1] = -1.0
    s[..., 2, 2] = -500.0 + 25.0 * (-1.0) ** np.arange(8)[:, None, None]
    q = field.field_quantities(_field_of(s, x, y, z))
    assert q["field_sigma33_roughness"] == pytest.approx(25.0, rel=1e-12)
    assert q["field_sigma33_mean"] == pytest.approx(-500.0, rel=1e-12)
    assert q["field_sigma33_gradient"] == pytest.approx(0.0, abs=1e-9)
