"""Stress field on a grid: cubic-spline interpolation of the representative-sphere stresses
and the principal stresses and directions (docs/physics.md, "Representative spheres and the
field"; paper section 3.3, Figs. 9, 10).

Units: stress in Pa, coordinates in m, directions dimensionless (unit vectors).

Sign convention: stresses are negative in compression. The principal stresses are the
eigenvalues sorted ascending, so ``principal = 1`` is the most compressive (most negative)
one and ``principal = 3`` the least compressive; ``principal_direction[..., :, k]`` is the
unit eigenvector of ``principal_stress[..., k]`` (σ_1 trajectories follow column 0).

Method
------
The paper "displays the stress tensor components on a spatial grid using a three-dimensional
cubic spline interpolation/extrapolation procedure". :func:`interpolate` does this with a
tensor-product spline built from :func:`scipy.interpolate.make_interp_spline`, applied along
x, then y, then z (the tensor-product interpolant is separable, so interpolating axis by axis
onto the grid's coordinates gives exactly its values on the tensor grid). Along each axis the
spline has degree ``k = min(3, n - 1)`` for ``n`` lattice points, with scipy's default
not-a-knot end conditions and ``extrapolate=True``:

- n >= 5: not-a-knot cubic spline;
- n = 4: the interpolating cubic polynomial (not-a-knot with 4 points);
- n = 3: the interpolating quadratic; n = 2: linear; n = 1: constant along that axis.

Hence the interpolant reproduces every polynomial of degree <= min(3, n - 1) in each variable
exactly, inside the lattice and outside it. Outside the lattice of sphere centres (between
the outermost centres and the walls) the values are the end pieces' polynomials continued;
this is reliable over a fraction of a lattice spacing, as here, and not far beyond.
``scipy.interpolate.RegularGridInterpolator(method="cubic", fill_value=None)`` was not used:
it refuses axes with fewer than 4 points, and in scipy 1.17 it fits its N-D spline with an
iterative sparse solver (``gcrotmk``, default tolerance), so it reproduces a tricubic only to
about 1e-4 relative, against round-off (1e-14) for the axis-by-axis direct fits here.

:func:`principal` eigen-decomposes the symmetric part ``0.5 (s + s^T)`` with
:func:`numpy.linalg.eigh`: the homogenised tensor of Eq. 1 can be slightly asymmetric, and the
principal axes are taken as those of its symmetric part. Each eigenvector's sign is fixed so
that directions are reproducible: its largest-magnitude component is made positive, where
components within ``SIGN_TIE_TOL`` of the largest magnitude count as tied and the first of the
tied ones (x before y before z) is used. For repeated eigenvalues the eigenvectors span the
eigenspace but the basis within it is whatever LAPACK returns.

:func:`stress_field` applies both to a lattice of sphere stresses, giving the arrays of
``field.nc`` (its dataset: :func:`granular.io.datasets.field_dataset`); :func:`grid_for_box`
makes the grid, wall to wall; :func:`field_quantities` sums up what a field shows.
"""

import numpy as np
from scipy.interpolate import make_interp_spline

from . import spheres, stress

AXES = ["x", "y", "z"]

SIGN_TIE_TOL = 1e-9
"""Components of a unit eigenvector whose magnitudes differ from the largest by less than
this count as tied for the sign rule (the first tied component is made positive)."""


def _axis(name, coords):
    c = np.asarray(coords, dtype=float)
    if c.ndim != 1 or c.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array, got shape {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ValueError(f"{name} must be finite")
    return c


def _interp_axis(points, values, targets, axis):
    """Spline of degree min(3, n-1) through ``values`` along ``axis``, evaluated at ``targets``."""
    n = points.size
    if n == 1:
        shape = list(values.shape)
        shape[axis] = targets.size
        return np.broadcast_to(values, shape).copy()
    spline = make_interp_spline(points, values, k=min(3, n - 1), axis=axis)
    return spline(targets, extrapolate=True)


def interpolate(lattice_x, lattice_y, lattice_z, values, grid_x, grid_y, grid_z):
    """Tensor-product cubic-spline interpolation/extrapolation from a lattice to a grid.

    ``values`` has shape ``(nx, ny, nz, ...)``: one value (or tensor, e.g. trailing ``(3, 3)``)
    per lattice point ``(lattice_x[a], lattice_y[b], lattice_z[c])``; the lattice axes are
    strictly increasing, possibly non-uniform. Returns the interpolant on the tensor grid,
    shape ``(len(grid_x), len(grid_y), len(grid_z), ...)``; grid points outside the lattice are
    extrapolated. Along an axis of ``n`` lattice points the degree is ``min(3, n - 1)`` (see the
    module docstring).
    """
    lattice = [_axis(f"lattice_{a}", c) for a, c in zip(AXES, (lattice_x, lattice_y, lattice_z))]
    grid = [_axis(f"grid_{a}", c) for a, c in zip(AXES, (grid_x, grid_y, grid_z))]
    out = np.asarray(values, dtype=float)
    expected = tuple(c.size for c in lattice)
    if out.ndim < 3 or out.shape[:3] != expected:
        raise ValueError(f"values must have shape {expected} + trailing dims, got {out.shape}")
    if not np.all(np.isfinite(out)):
        raise ValueError("values must be finite (a NaN would spread along the splines)")
    for axis, (a, pts) in enumerate(zip(AXES, lattice)):
        if np.any(np.diff(pts) <= 0):
            raise ValueError(f"lattice_{a} must be strictly increasing")
        out = _interp_axis(pts, out, grid[axis], axis)
    return out


def principal(stress):
    """Principal stresses and directions of ``stress`` of shape ``(..., 3, 3)``.

    Returns ``(values, directions)``: ``values`` (..., 3) ascending, i.e. most compressive
    first; ``directions`` (..., 3, 3) with ``directions[..., :, k]`` the unit eigenvector of
    ``values[..., k]``, sign fixed so that its largest-magnitude component is positive (ties:
    the first one). The decomposition is of the symmetric part ``0.5 (s + s^T)``. Tensors
    with a non-finite entry give NaN values and directions.
    """
    s = np.asarray(stress, dtype=float)
    if s.ndim < 2 or s.shape[-2:] != (3, 3):
        raise ValueError(f"stress must have shape (..., 3, 3), got {s.shape}")
    sym = 0.5 * (s + np.swapaxes(s, -1, -2))
    bad = ~np.all(np.isfinite(sym), axis=(-2, -1))
    if np.any(bad):
        sym = np.where(bad[..., None, None], 0.0, sym)
    values, vectors = np.linalg.eigh(sym)  # ascending eigenvalues, columns are eigenvectors
    mag = np.abs(vectors)
    tied = mag >= mag.max(axis=-2, keepdims=True) - SIGN_TIE_TOL
    pick = np.argmax(tied, axis=-2)[..., None, :]  # first tied component of each column
    sign = np.where(np.take_along_axis(vectors, pick, axis=-2) < 0, -1.0, 1.0)
    vectors = vectors * sign
    if np.any(bad):
        values = np.where(bad[..., None], np.nan, values)
        vectors = np.where(bad[..., None, None], np.nan, vectors)
    return values, vectors


def stress_field(lattice_x, lattice_y, lattice_z, stress_lattice, grid_x, grid_y, grid_z):
    """The stress field on a grid: the sphere stresses ``stress_lattice`` (nx, ny, nz, 3, 3)
    (Pa) on the lattice interpolated onto the grid (m) by :func:`interpolate`, with their
    :func:`principal` stresses and directions there.

    Returns a dict: the grid ``x``, ``y``, ``z`` (m), ``stress`` (gx, gy, gz, 3, 3) (Pa),
    ``principal_stress`` (gx, gy, gz, 3) (Pa, most compressive first) and
    ``principal_direction`` (gx, gy, gz, 3, 3) (1; column k the direction of stress k); the
    ``field.nc`` dataset of it is :func:`granular.io.datasets.field_dataset`.
    """
    s = np.asarray(stress_lattice, dtype=float)
    if s.ndim != 5 or s.shape[3:] != (3, 3):
        raise ValueError(f"stress_lattice must have shape (nx, ny, nz, 3, 3), got {s.shape}")
    grid = [_axis(f"grid_{a}", c) for a, c in zip(AXES, (grid_x, grid_y, grid_z))]
    stress = interpolate(lattice_x, lattice_y, lattice_z, s, *grid)
    values, directions = principal(stress)
    return {**dict(zip(AXES, grid)), "stress": stress, "principal_stress": values,
            "principal_direction": directions}


def grid_for_box(lower, upper, spacing):
    """Grid coordinates from wall to wall, inclusive: one 1-D array per axis of ``lower`` and
    ``upper`` (m), each ``linspace(lower, upper, n)`` with ``n = max(2, round(extent/spacing) +
    1)`` so that the points are about ``spacing`` (m; a scalar or one per axis) apart."""
    lo = np.atleast_1d(np.asarray(lower, dtype=float))
    hi = np.atleast_1d(np.asarray(upper, dtype=float))
    if lo.ndim != 1 or lo.shape != hi.shape:
        raise ValueError("lower and upper must be 1-D and of the same length")
    h = np.broadcast_to(np.asarray(spacing, dtype=float), lo.shape)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(np.isfinite(h))):
        raise ValueError("lower, upper and spacing must be finite")
    if np.any(hi <= lo):
        raise ValueError("upper must exceed lower on every axis")
    if np.any(h <= 0):
        raise ValueError("spacing must be positive")
    return tuple(np.linspace(a, b, max(2, int(np.rint((b - a) / d)) + 1))
                 for a, b, d in zip(lo, hi, h))


def field_quantities(field):
    """The :data:`granular.analysis.quantities.FIELD_QUANTITIES` of a field (a dict of
    :func:`stress_field`, or ``field.nc``): on the mid-section, the mean of σ_33 (Pa), the slope
    of its row means against height z (Pa/m, positive where compression grows with depth), its
    RMS about the row means (Pa) and the mean angle between the σ_1 direction and the vertical
    (degrees)."""
    y = np.asarray(field["y"], dtype=float)
    z = np.asarray(field["z"], dtype=float)
    iy = int(np.argmin(np.abs(y - 0.5 * (y.min() + y.max()))))
    s33 = np.asarray(field["stress"], dtype=float)[:, iy, :, 2, 2]        # (x, z)
    rows = s33.mean(axis=0)
    n1 = np.asarray(field["principal_direction"], dtype=float)[:, iy, :, :, 0]
    tilt = np.degrees(np.arccos(np.clip(np.abs(n1[..., 2]), 0.0, 1.0)))
    return {"field_sigma33_mean": float(s33.mean()),
            "field_sigma33_gradient": float(np.polyfit(z, rows, 1)[0]),
            "field_sigma33_roughness": float(np.sqrt(((s33 - rows) ** 2).mean())),
            "field_sigma1_tilt": float(tilt.mean())}


def state_field(state, spacing, radius, grid_spacing):
    """The :func:`stress_field` of a state (dict as :func:`granular.analysis.stress.eq1`
    takes) from its representative spheres of ``radius`` (m) on a lattice of ``spacing`` (m),
    on a grid of about ``grid_spacing`` (m) from wall to wall: what ``spheres.nc`` and
    ``field.nc`` hold, in memory."""
    axes, index, _, measured = spheres.lattice(state, spacing, radius)
    lower, upper = stress.box_bounds(state)
    return stress_field(*axes, spheres.lattice_values(axes, index, measured["stress"]),
                        *grid_for_box(lower, upper, grid_spacing))
