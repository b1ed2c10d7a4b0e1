"""Representative (measurement) spheres: porosity and stress on a lattice through the box
(paper, section 3.3).

Units: m, m^3, Pa; compression negative. For a sphere S of centre C and radius rho:

- ``volume``: S clipped by the walls it crosses (exact,
  :func:`granular.analysis.geometry.sphere_in_box_volume`).
- ``solid_volume``: material inside S with overlaps excluded (PFC's porosity definition,
  docs/formulas.md, "Exact volumes"): the sum of the exact particle-S intersections (lenses),
  minus the exact lens of every particle pair and the exact cap of every particle-wall overlap
  whose contact point lies in S (an overlap counted twice by the intersections is removed once,
  and the part of a particle pushed through a wall is not material of the box).
- ``porosity`` = 1 - solid_volume/volume.
- ``stress``: measurement-sphere averaging (Potyondy & Cundall 2004, Int. J. Rock Mech. Min.
  Sci. 41, 1329, Eq. 12; Itasca PFC3D "measurement sphere"):

      sigma_S = (1 - n_S)/(sum_{p in S} V_p) * sum_{p in S} sum_{c of p} F^c (x) (x^c - x^p)

  over the particles whose centres lie in S, V_p their volumes: Eq. 1 per particle, normalised
  by the particles' own volume and scaled by the sphere's solid fraction, so that a uniform
  packing gives the whole-volume stress of Eq. 1 in every sphere.
"""

import numpy as np
from scipy.spatial import cKDTree

from . import geometry, stress


def lattice_axes(lower, upper, spacing):
    """Centre coordinates along each axis (list of 3 arrays, m): an even grid of about
    ``spacing`` (m) from wall to wall, both walls included.

    Centres on the walls measure the stress at the walls themselves (their spheres clipped
    exactly by the walls), so the spline field needs no extrapolation beyond the lattice:
    extrapolating cubics from centres half a spacing inside overshoots at the walls and
    corners by several times the data range."""
    axes = []
    for lo, hi in zip(lower, upper):
        n = max(1, int(round((hi - lo) / spacing)))
        axes.append(np.linspace(lo, hi, n + 1))
    return axes


def measure(state, centres, radius, lower=None, upper=None):
    """Volume, solid volume, porosity, particle count and stress (Pa) of spheres of radius
    ``radius`` (m) at ``centres`` (M, 3) in a state (dict as
    :func:`granular.analysis.stress.eq1` takes).

    The box defaults to :func:`granular.analysis.stress.box_bounds` of the state. Returns a dict
    of arrays: volume (M,), solid_volume (M,), porosity (M,), n_particles (M,), stress
    (M, 3, 3).
    """
    if lower is None or upper is None:
        lower, upper = stress.box_bounds(state)
    centres = np.atleast_2d(np.asarray(centres, float))
    m = len(centres)
    pos = np.asarray(state["position"], float)
    r = np.asarray(state["radius"], float)
    first = np.asarray(state["contact_first"], np.int64)
    second = np.asarray(state["contact_second"], np.int64)
    point = np.asarray(state["contact_point"], float).reshape(-1, 3)
    moments = stress.particle_moments(state)
    vp = geometry.sphere_volume(r)

    # volume of each contact's overlap: lens for pairs, cap beyond the plane for walls
    pair = second >= 0
    overlap = np.zeros(len(first))
    d = np.linalg.norm(pos[first[pair]] - pos[second[pair]], axis=1)
    overlap[pair] = geometry.lens_volume(r[first[pair]], r[second[pair]], d)
    wall = ~pair
    h = r[first[wall]] - np.linalg.norm(point[wall] - pos[first[wall]], axis=1)
    overlap[wall] = geometry.cap_volume(r[first[wall]], h)

    volume = geometry.sphere_in_box_volume(centres, np.full(m, radius), lower, upper)
    solid = np.zeros(m)
    count = np.zeros(m, np.int64)
    sig = np.zeros((m, 3, 3))
    ptree = cKDTree(pos)
    ctree = cKDTree(point) if len(point) else None
    near = ptree.query_ball_point(centres, radius + r.max())
    inside_c = ctree.query_ball_point(centres, radius) if ctree is not None else [[]] * m
    for k in range(m):
        idx = np.asarray(near[k], np.int64)
        dist = np.linalg.norm(pos[idx] - centres[k], axis=1)
        solid[k] = geometry.lens_volume(r[idx], radius, dist).sum()
        solid[k] -= overlap[np.asarray(inside_c[k], np.int64)].sum()
        mine = idx[dist < radius]
        count[k] = len(mine)
        if len(mine):
            sig[k] = moments[mine].sum(axis=0) / vp[mine].sum()
    solid = np.clip(solid, 0.0, volume)
    fraction = np.where(volume > 0, solid / np.where(volume > 0, volume, 1.0), 0.0)
    return dict(volume=volume, solid_volume=solid, porosity=1.0 - fraction, n_particles=count,
                stress=sig * fraction[:, None, None])


def lattice(state, spacing, radius):
    """Measure spheres of ``radius`` (m) on a lattice of ``spacing`` (m) over the state's box.

    Returns ``(axes, index (M, 3), centres (M, 3), measure dict)``; sphere k sits at
    ``(axes[0][index[k,0]], axes[1][index[k,1]], axes[2][index[k,2]])``.
    """
    lower, upper = stress.box_bounds(state)
    axes = lattice_axes(lower, upper, spacing)
    index = np.stack(np.meshgrid(*[np.arange(len(a)) for a in axes], indexing="ij"),
                     axis=-1).reshape(-1, 3)
    centres = np.column_stack([axes[d][index[:, d]] for d in range(3)])
    return axes, index, centres, measure(state, centres, radius, lower, upper)


def lattice_values(axes, index, values):
    """The per-sphere ``values`` (M, ...) of :func:`lattice` on its grid, shape
    ``(nx, ny, nz, ...)``."""
    values = np.asarray(values)
    grid = np.zeros(tuple(len(a) for a in axes) + values.shape[1:])
    grid[index[:, 0], index[:, 1], index[:, 2]] = values
    return grid
