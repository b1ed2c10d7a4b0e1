"""3-D views of the particles: orthographic projections drawn by the painter's algorithm.

Units: positions, radii and screen coordinates in m (an orthographic view keeps lengths
perpendicular to the eye); angles in degrees.

The spheres are sorted by depth and each is drawn, far to near, as a shaded disc of its exact
projected radius (concentric discs lit from the upper left), so N = 8000 renders in seconds.
Box edges hidden behind the packing are drawn under the spheres, the others over them; the
global axes x, y, z (m) are ticked along three bottom and side edges of the box. The view is
fitted to the box and the axis labels (:func:`_fit_view`) before the spheres are added.
"""

import numpy as np
from matplotlib import ticker
from matplotlib.collections import EllipseCollection, PolyCollection

from ..model.scene import WALL_LABELS

VIEW = (22.0, -60.0)
"""Default 3-D view (elevation, azimuth) in degrees, as matplotlib's ``view_init``: the eye
looks from +x, -y and above."""


def camera(elev=VIEW[0], azim=VIEW[1]):
    """``(eye, right, up)``: orthonormal vectors of the view (``eye`` points from the scene
    to the viewer) for matplotlib-style ``elev``/``azim`` in degrees."""
    e, a = np.radians([elev, azim])
    eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    up = np.cross(eye, right)
    return eye, right, up


def project(points, elev=VIEW[0], azim=VIEW[1]):
    """Orthographic projection of ``points`` (..., 3) (m): ``(screen (..., 2), depth (...))``,
    both in m; larger depth is nearer the viewer."""
    eye, right, up = camera(elev, azim)
    p = np.asarray(points, float)
    return np.stack([p @ right, p @ up], axis=-1), p @ eye


def sphere_projection(position, radius, elev=VIEW[0], azim=VIEW[1]):
    """What a 3-D view draws of spheres at ``position`` (N, 3) with ``radius`` (N,) (m).

    Returns a dict: ``order`` (N,) the drawing order, far to near (painter's algorithm);
    ``xy`` (N, 2) the projected centres (m) and ``r`` (N,) the projected radii (m; an
    orthographic view keeps the radius), both in drawing order; ``depth`` (N,) in drawing
    order, ascending."""
    xy, depth = project(position, elev, azim)
    order = np.argsort(depth, kind="stable")
    return {"order": order, "xy": xy[order], "r": np.asarray(radius, float)[order],
            "depth": depth[order]}


# (radius fraction, shade factor) of the concentric discs of a shaded sphere; the last disc
# is the highlight (blended towards white); discs are shifted towards the light.
_SHADES = ((1.00, 0.45), (0.94, 0.66), (0.84, 0.86), (0.68, 1.00), (0.22, None))
_LIGHT = np.array([-0.42, 0.46])    # direction of the highlight on screen (fraction of r)


def _draw_spheres(ax, position, radius, rgba, elev, azim, zorder=2):
    """Shaded spheres in painter's order; returns the projection dict and the collection."""
    proj = sphere_projection(position, radius, elev, azim)
    rgb = np.asarray(rgba, float)[proj["order"], :3]
    n, k = len(rgb), len(_SHADES)
    frac = np.array([s for s, _ in _SHADES])
    offsets = (proj["xy"][:, None, :] + ((1.0 - frac)[None, :, None] * proj["r"][:, None, None])
               * _LIGHT[None, None, :])
    diam = 2.0 * proj["r"][:, None] * frac[None, :]
    faces = np.empty((n, k, 4))
    for m, (_, shade) in enumerate(_SHADES):
        faces[:, m, :3] = rgb + (1.0 - rgb) * 0.55 if shade is None else rgb * shade
    faces[..., 3] = 1.0
    edges = np.zeros((n, k, 4))
    edges[:, 0, :3] = rgb * 0.25
    edges[:, 0, 3] = 1.0
    widths = np.zeros((n, k))
    widths[:, 0] = 0.15
    coll = EllipseCollection(diam.ravel(), diam.ravel(), np.zeros(n * k), units="xy",
                             offsets=offsets.reshape(-1, 2), offset_transform=ax.transData,
                             facecolors=faces.reshape(-1, 4), edgecolors=edges.reshape(-1, 4),
                             linewidths=widths.ravel(), zorder=zorder)
    ax.add_collection(coll)
    return proj, coll


_FACES = {  # wall -> (axis, which bound, outward normal)
    "x_min": (0, 0, (-1, 0, 0)), "x_max": (0, 1, (1, 0, 0)),
    "y_min": (1, 0, (0, -1, 0)), "y_max": (1, 1, (0, 1, 0)),
    "z_min": (2, 0, (0, 0, -1)), "z_max": (2, 1, (0, 0, 1)),
}


def _corner(lower, upper, bits):
    return np.array([(lower, upper)[b][a] for a, b in enumerate(bits)])


def _face_polygon(lower, upper, wall):
    axis, side, _ = _FACES[wall]
    a, b = [c for c in range(3) if c != axis]
    pts = []
    for ba, bb in ((0, 0), (1, 0), (1, 1), (0, 1)):
        bits = [0, 0, 0]
        bits[axis], bits[a], bits[b] = side, ba, bb
        pts.append(_corner(lower, upper, bits))
    return np.array(pts)


def _draw_box(ax, lower, upper, present, elev, azim):
    """Outline the box [lower, upper]: present back walls lightly filled behind the particles,
    edges hidden by the packing under the spheres (zorder 1) and the others over them
    (zorder 3); edges of absent walls only dotted."""
    eye, _, _ = camera(elev, azim)
    front = {w: float(np.dot(_FACES[w][2], eye)) > 0 for w in WALL_LABELS}
    back_fill = [project(_face_polygon(lower, upper, w), elev, azim)[0]
                 for w in WALL_LABELS if present[w] and not front[w]]
    if back_fill:
        ax.add_collection(PolyCollection(back_fill, facecolors=(0.5, 0.5, 0.5, 0.12),
                                         edgecolors="none", zorder=0.5))
    for bits in np.ndindex(2, 2, 2):
        for axis in range(3):
            if bits[axis]:
                continue
            end = list(bits)
            end[axis] = 1
            p = np.array([_corner(lower, upper, bits), _corner(lower, upper, end)])
            walls = [w for w in WALL_LABELS
                     if _FACES[w][0] != axis and bits[_FACES[w][0]] == _FACES[w][1]]
            visible = any(front[w] for w in walls)
            solid = any(present[w] for w in walls)
            xy = project(p, elev, azim)[0]
            ax.plot(xy[:, 0], xy[:, 1], color="0.15", lw=0.7 if solid else 0.5,
                    ls="-" if solid else ":", zorder=3 if visible else 1,
                    solid_capstyle="round")


def _align(d):
    ha = "right" if d[0] < -0.35 else "left" if d[0] > 0.35 else "center"
    va = "top" if d[1] < -0.35 else "bottom" if d[1] > 0.35 else "center"
    return ha, va


def _draw_axes3d(ax, lower, upper, elev, azim):
    """Global axes x, y, z (m): ticks and labels along three bottom/side edges of the box."""
    eye, right, _ = camera(elev, azim)
    corners = np.array([_corner(lower, upper, b) for b in np.ndindex(2, 2, 2)])
    span = np.ptp(project(corners, elev, azim)[0], axis=0).max()
    tick, gap, lab = 0.018 * span, 0.035 * span, 0.15 * span
    yb = 0 if eye[1] < 0 else 1          # y side facing the viewer: the x axis runs along it
    xb = 1 if eye[0] > 0 else 0          # x side facing the viewer: the y axis runs along it
    bottom = [(bx, by) for bx in (0, 1) for by in (0, 1)]
    sx = [np.dot(_corner(lower, upper, (bx, by, 0)), right) for bx, by in bottom]
    zb = bottom[int(np.argmin(sx))]      # leftmost vertical edge carries the z axis
    specs = [
        (0, (None, yb, 0), np.array([0.0, 2 * yb - 1, 0.0]), "x (m)"),
        (1, (xb, None, 0), np.array([2 * xb - 1, 0.0, 0.0]), "y (m)"),
        (2, (zb[0], zb[1], None), None, "z (m)"),
    ]
    for axis, fixed, outward, label in specs:
        lo, hi = lower[axis], upper[axis]
        base = np.array([(lower, upper)[b][a] if b is not None else 0.0
                         for a, b in enumerate(fixed)])
        if outward is None:
            d = np.array([-1.0, 0.0])
        else:
            d = project(outward, elev, azim)[0]
            d = d / np.linalg.norm(d)
        ha, va = _align(d)
        values = ticker.MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
        values = values[(values >= lo - 1e-9 * (hi - lo)) & (values <= hi + 1e-9 * (hi - lo))]
        # the z axis's lowest label would sit on the x (or y) axis's first one
        shared = axis == 2 and (zb[1] == yb or zb[0] == xb)
        for v in values:
            p = base.copy()
            p[axis] = v
            s = project(p, elev, azim)[0]
            ax.plot([s[0], s[0] + tick * d[0]], [s[1], s[1] + tick * d[1]], color="0.15",
                    lw=0.6, zorder=3)
            if shared and abs(v - lo) <= 1e-9 * (hi - lo):
                continue
            ax.text(*(s + gap * d), f"{round(v, 10):g}", ha=ha, va=va, fontsize=7, zorder=4)
        p = base.copy()
        p[axis] = 0.5 * (lo + hi)
        s = project(p, elev, azim)[0]
        if axis == 2:
            ax.text(*(s + 0.8 * lab * d), label, ha="center", va="center", rotation=90,
                    zorder=4)
        else:
            ax.text(*(s + lab * d), label, ha="center", va="center", zorder=4)
    xy = project(corners, elev, azim)[0]
    lo2, hi2 = xy.min(axis=0), xy.max(axis=0)
    ax.set_xlim(lo2[0] - 0.17 * span, hi2[0] + 0.17 * span)
    ax.set_ylim(lo2[1] - 0.17 * span, hi2[1] + 0.02 * span)
    ax.set_aspect("equal", adjustable="box")
    ax.set_axis_off()
    return xy


def _fit_view(fig, ax, xy, margin=0.01, rounds=3):
    """Fit the limits of a 3-D view's axes to the projected box corners ``xy`` and the axis
    labels drawn so far (their extents depend on the scale, hence a few rounds); call it
    with the figure's layout complete (colour bar, title) and before the spheres are added."""
    for _ in range(rounds):
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        inv = ax.transData.inverted()
        pts = [xy] + [inv.transform(t.get_window_extent(renderer).get_points())
                      for t in ax.texts]
        pts = np.vstack(pts)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        m = margin * float((hi - lo).max())
        ax.set_xlim(lo[0] - m, hi[0] + m)
        ax.set_ylim(lo[1] - m, hi[1] + m)


def _box_bounds(position, radius, present, wall_position):
    """Box of a view: wall planes where walls exist, else the particles' extreme surfaces."""
    pos, r = np.asarray(position, float), np.asarray(radius, float)
    lower, upper = (pos - r[:, None]).min(axis=0), (pos + r[:, None]).max(axis=0)
    for w in WALL_LABELS:
        if present[w]:
            axis, side, _ = _FACES[w]
            (lower, upper)[side][axis] = wall_position[w]
    return lower, upper

