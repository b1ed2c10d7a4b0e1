"""Figures of the paper (Balevičius & Markauskas 2007, Figs. 2-10) and of the μ x N sweep,
drawn from the project's datasets (DESIGN.md, "Figures and tables", "Dataset contract").

Every function takes xarray Datasets and an output path, writes one PNG atomically (a
temporary file in the same folder, then :func:`os.replace`, so a reader never sees half a
file and a failed save leaves nothing behind) and returns ``None`` (:func:`sweep_figures`
returns the paths it wrote). Every number drawn comes from the datasets passed in. The
arrays a figure draws are computed by public helpers (``*_series``, :func:`midsection`,
:func:`trajectory_segments`, :func:`sphere_projection`, :func:`sweep_statistics`) so that
they can be checked against the datasets independently of the drawing.

Units: lengths in m, forces in N, stresses in Pa (negative in compression, as in the
datasets and the paper), time in s; ratios are dimensionless.

Figures
-------
:func:`settling_snapshot` -- paper Fig. 2 (``fig2``): the particles at the first requested
    snapshot of ``settled.nc`` (t = 1 s; the title gives the snapshot's actual time), falling
    into the box: 3-D view of x, y, z (m), the walls outlined, the box drawn up to the top of
    the highest particle.
:func:`assembly` -- Figs. 3 (μ = 0) and 6 (μ = 0.3) (``fig3``/``fig6``): the settled
    assembly, each particle a shaded sphere of its own radius coloured by the sum of its
    particle-contact force magnitudes Σ_{j≠i} |F_ij| (N), colour bar in N.
:func:`reactions` -- Figs. 4 and 7 (``fig4``/``fig7``): the vertical reactions of the top
    (z_max) and bottom (z_min) walls, the weight W and the horizontal reaction averaged over
    the four lateral walls, (1/4) Σ |R_lateral| (normal components), all in N against the
    compaction time (s). The top and bottom reactions are the normal forces the particles
    exert on those walls, compression positive (R_top = F_z on z_max, R_bottom = -F_z on
    z_min); they are positive magnitudes whenever the wall is loaded.
:func:`normal_stresses` -- Figs. 5 and 8 (``fig5``/``fig8``): σ_11, σ_22, σ_33 (Pa) against
    the compaction time, Eq. 1 (volume average of contact forces) as thin lines and Eq. 2
    (mean wall reactions over the face areas) as bold lines, one colour per component.
:func:`sigma33_midsection` -- Fig. 9 (``fig9``): filled contours of σ_33 (Pa) of
    ``field.nc`` on the vertical mid-section (the grid plane y nearest the middle of the
    box) over x and z (m), equal aspect.
:func:`principal_trajectories` -- Fig. 10 (``fig10``): trajectories of the most compressive
    principal stress σ_1 on the same mid-section: the in-plane (x, z) projection of its unit
    direction n_1 as headless segments centred at subsampled grid points (or, with
    ``style="streamlines"``, integrated trajectories of the direction field), coloured by
    |σ_1| (Pa).
:func:`sweep_figures` -- the sweep summary: ``stress_vs_N.png`` (shear-stress magnitude, Pa,
    and normal-stress anisotropy against N, one line per μ; the paper expects both to vanish
    as N grows), ``walls_vs_mu.png`` (lateral-to-vertical stress ratio of Eq. 1 and the
    fraction of the weight carried by the lateral walls against μ, one line per N) and
    ``solid_fraction_vs_mu.png`` (solid fraction against μ, one line per N). Where a (μ, N)
    pair has several seeds the mean is drawn with error bars spanning the min-max over the
    seeds (the legend says so); with one seed, plain markers and lines.

Style: the non-interactive Agg backend; sized for one journal column (:data:`FIGSIZE`: 3.5 in
wide, 2-D plots 2.6-3.0 in high, 3-D views up to 4.5 in; the two mid-sections, whose equal
aspect fixes their shape, 2.6 x 3.0 in so that they carry no empty margin); fonts 7-8 pt;
mathtext labels with units; perceptually uniform colour maps (viridis) and the
colour-blind-safe Okabe-Ito line colours; PNG at 300 dpi with matplotlib's constrained
layout ("compressed" for the fixed-aspect mid-sections), never ``bbox_inches="tight"``, so a
figure's pixel size is exactly ``FIGSIZE[name] * DPI``. Each figure is closed after saving,
also when saving fails. The PNG's ``Source`` metadata names the granular version and the
``dataset_id`` of the datasets drawn.

3-D views are orthographic projections drawn by the painter's algorithm: the spheres are
sorted by depth and each is drawn, far to near, as a shaded disc of its exact projected
radius (concentric discs lit from the upper left), so N = 8000 renders in seconds. Box edges
hidden behind the packing are drawn under the spheres, the others over them.
"""

import contextlib
import json
import os
import tempfile

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import colors as mcolors  # noqa: E402
from matplotlib import ticker  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.collections import EllipseCollection, LineCollection, PolyCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from . import __version__  # noqa: E402

DPI = 300
"""Resolution of every PNG (dots per inch)."""

FIGSIZE = {
    "settling_snapshot": (3.5, 4.5),
    "assembly": (3.5, 4.0),
    "reactions": (3.5, 2.8),
    "normal_stresses": (3.5, 2.8),
    "sigma33_midsection": (2.6, 3.0),
    "principal_trajectories": (2.6, 3.0),
    "stress_vs_N": (3.5, 3.0),
    "walls_vs_mu": (3.5, 3.0),
    "solid_fraction_vs_mu": (3.5, 2.6),
}
"""Figure sizes (width, height) in inches, by function (or sweep file) name."""

VIEW = (22.0, -60.0)
"""Default 3-D view (elevation, azimuth) in degrees, as matplotlib's ``view_init``: the eye
looks from +x, -y and above."""

STYLE = {
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "legend.fontsize": 7,
    "legend.title_fontsize": 7,
    "axes.linewidth": 0.6,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.minor.width": 0.4,
    "ytick.minor.width": 0.4,
    "xtick.major.size": 3.0,
    "ytick.major.size": 3.0,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "lines.linewidth": 1.0,
    "lines.markersize": 3.5,
    "legend.frameon": False,
    "legend.handlelength": 1.8,
    "mathtext.fontset": "dejavusans",
    "savefig.dpi": DPI,
    "figure.dpi": 100,
    "image.cmap": "viridis",
}
"""Matplotlib rc settings applied (locally) while a figure is drawn."""

COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
          "#F0E442")
"""Okabe-Ito colour-blind-safe line colours, in order of use."""

CMAP = "viridis"
PARTICLE_COLOR = "#d39a4a"
"""Colour of the particles of Fig. 2 (no quantity is mapped to colour there)."""

_WALLS = ("x_min", "x_max", "y_min", "y_max", "z_min", "z_max")
_LATERAL = ("x_min", "x_max", "y_min", "y_max")


# -- writing -------------------------------------------------------------------------------

def _sources(*datasets):
    ids = [ds.attrs.get("dataset_id") for ds in datasets if ds is not None]
    ids = [i for i in ids if i]
    return f"granular {__version__}" + (f"; datasets {' '.join(ids)}" if ids else "")


def _save(fig, out, sources=""):
    """Write ``fig`` to ``out`` as PNG at :data:`DPI`, atomically: a temporary file in the
    same folder renamed onto ``out``; on failure the temporary file is removed and ``out``
    is left as it was."""
    out = os.fspath(out)
    folder = os.path.dirname(os.path.abspath(out))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(out)}.", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        fig.savefig(tmp, format="png", dpi=DPI,
                    metadata={"Software": f"granular {__version__}, matplotlib "
                                          f"{matplotlib.__version__}",
                              "Source": sources or f"granular {__version__}"})
        os.chmod(tmp, 0o644)
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)
        raise


@contextlib.contextmanager
def _figure(name, layout="constrained", **kwargs):
    """A new figure of size ``FIGSIZE[name]`` with :data:`STYLE` and a constrained layout
    (``"compressed"`` for fixed-aspect axes with a colour bar), closed on leaving."""
    with plt.rc_context(STYLE):
        fig = plt.figure(figsize=FIGSIZE[name], layout=layout, **kwargs)
        try:
            yield fig
        finally:
            plt.close(fig)


def _friction(ds):
    """μ from the dataset's ``parameters`` attribute, or None."""
    try:
        mu = json.loads(ds.attrs.get("parameters", "{}")).get("contact", {}).get("friction")
    except (TypeError, ValueError, AttributeError):
        return None
    return None if mu is None else float(mu)


def _require(ds, names, what):
    missing = [n for n in names if n not in ds.variables]
    if missing:
        src = ds.encoding.get("source", "dataset")
        raise ValueError(f"{what}: {src} lacks the variables {missing}")


# -- 3-D views: orthographic projection, painter's algorithm ---------------------------------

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
    front = {w: float(np.dot(_FACES[w][2], eye)) > 0 for w in _WALLS}
    back_fill = [project(_face_polygon(lower, upper, w), elev, azim)[0]
                 for w in _WALLS if present[w] and not front[w]]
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
            walls = [w for w in _WALLS if _FACES[w][0] != axis and bits[_FACES[w][0]] == _FACES[w][1]]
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
    for w in _WALLS:
        if present[w]:
            axis, side, _ = _FACES[w]
            (lower, upper)[side][axis] = wall_position[w]
    return lower, upper


def _walls_of(ds):
    present = {w: bool(p) for w, p in zip(ds["wall"].values.tolist(), ds["wall_present"].values)}
    position = {w: float(x) for w, x in zip(ds["wall"].values.tolist(), ds["wall_position"].values)}
    return present, position


def snapshot_series(settled):
    """What :func:`settling_snapshot` draws: the first requested snapshot of ``settled``.

    Returns a dict: ``requested`` and ``time`` (s), ``position`` (N, 3) and ``radius`` (N,)
    (m), ``lower`` and ``upper`` (3,) the box drawn (walls where present; the top at the
    highest particle's top), ``present`` (wall -> bool)."""
    _require(settled, ("snapshot_position", "snapshot_time", "radius", "wall_present",
                       "wall_position"), "settling_snapshot")
    if settled.sizes.get("snapshot", 0) == 0:
        raise ValueError("settling_snapshot: the dataset has no snapshot")
    order = np.argsort(settled["snapshot"].values)
    k = int(order[0])
    pos = settled["snapshot_position"].isel(snapshot=k).transpose("particle", "i").values
    r = settled["radius"].values
    present, wpos = _walls_of(settled)
    top_absent = dict(present, z_max=False)
    lower, upper = _box_bounds(pos, r, top_absent, wpos)
    return {"requested": float(settled["snapshot"].values[k]),
            "time": float(settled["snapshot_time"].values[k]), "position": pos, "radius": r,
            "lower": lower, "upper": upper, "present": present}


def settling_snapshot(settled, out, title=None, elev=VIEW[0], azim=VIEW[1]):
    """Paper Fig. 2: the particles of ``settled`` (``settled.nc``) at its first requested
    snapshot (t = 1 s) in the box, 3-D view with the global axes (m). Writes ``out`` (PNG)."""
    d = snapshot_series(settled)
    mu = _friction(settled)
    if title is None:
        title = (f"$\\mu$ = {mu:g}, " if mu is not None else "") + f"$t$ = {d['time']:.3g} s"
    with _figure("settling_snapshot") as fig:
        ax = fig.add_subplot()
        _draw_box(ax, d["lower"], d["upper"], d["present"], elev, azim)
        xy = _draw_axes3d(ax, d["lower"], d["upper"], elev, azim)
        ax.set_title(title)
        _fit_view(fig, ax, xy)
        rgba = np.tile(mcolors.to_rgba(PARTICLE_COLOR), (len(d["radius"]), 1))
        _draw_spheres(ax, d["position"], d["radius"], rgba, elev, azim)
        _save(fig, out, _sources(settled))


def assembly_series(state_ds):
    """What :func:`assembly` draws: ``position`` (N, 3), ``radius`` (N,) (m), ``force_sum``
    (N,) = Σ_{j≠i} |F_ij| (N, particle contacts, :func:`granular.stress.particle_force_sum`)
    and the box ``lower``/``upper`` (m; walls where present, else the particles' extremes)."""
    from . import datasets, stress
    state = datasets.state_from_dataset(state_ds)
    present, wpos = _walls_of(state_ds)
    lower, upper = _box_bounds(state["position"], state["radius"], present, wpos)
    return {"position": np.asarray(state["position"], float),
            "radius": np.asarray(state["radius"], float),
            "force_sum": stress.particle_force_sum(state), "lower": lower, "upper": upper,
            "present": present}


def assembly(state_ds, out, title=None, elev=VIEW[0], azim=VIEW[1], cmap=CMAP):
    """Paper Figs. 3 (μ = 0) and 6 (μ = 0.3): the assembly of ``state_ds`` (a state dataset,
    e.g. ``settled.nc``), particles as shaded spheres coloured by Σ_{j≠i}|F_ij| (N) with a
    colour bar, 3-D view. ``title`` defaults to μ from the dataset's parameters. Writes ``out``."""
    d = assembly_series(state_ds)
    if title is None:
        mu = _friction(state_ds)
        title = f"$\\mu$ = {mu:g}" if mu is not None else None
    f = d["force_sum"]
    norm = mcolors.Normalize(vmin=float(f.min()), vmax=float(f.max()) if f.max() > f.min()
                             else float(f.min()) + 1.0)
    sm = ScalarMappable(norm=norm, cmap=cmap)
    sm.set_array(f)
    with _figure("assembly") as fig:
        ax = fig.add_subplot()
        _draw_box(ax, d["lower"], d["upper"], d["present"], elev, azim)
        xy = _draw_axes3d(ax, d["lower"], d["upper"], elev, azim)
        cb = fig.colorbar(sm, ax=ax, orientation="horizontal", shrink=0.62, aspect=24,
                          pad=0.02)
        cb.set_label(r"$\Sigma_{j\neq i}\,|\mathbf{F}_{ij}|$ (N)")
        cb.ax.tick_params(labelsize=7, width=0.6, direction="out")
        cb.outline.set_linewidth(0.6)
        if title:
            ax.set_title(title)
        _fit_view(fig, ax, xy)
        _draw_spheres(ax, d["position"], d["radius"], sm.to_rgba(f), elev, azim)
        _save(fig, out, _sources(state_ds))


# -- time series -----------------------------------------------------------------------------

def reaction_series(compaction):
    """What :func:`reactions` draws (N against ``time``, s): ``top`` = F_z of the particles on
    the top wall z_max, ``bottom`` = -F_z on the floor z_min (both compression positive;
    NaN for an absent wall), ``weight`` = W and ``lateral`` = (1/4) Σ |R_lateral|, the mean
    over the present lateral walls of the magnitude of their normal force component."""
    _require(compaction, ("wall_force", "weight", "wall_present"), "reactions")
    wf = compaction["wall_force"].transpose("time", "wall", "i")
    present, _ = _walls_of(compaction)

    def comp(wall, axis):
        return wf.sel(wall=wall).isel(i=axis).values

    t = compaction["time"].values
    nan = np.full(t.shape, np.nan)
    lateral = [np.abs(comp(w, _FACES[w][0])) for w in _LATERAL if present[w]]
    return {"time": t,
            "top": comp("z_max", 2) if present["z_max"] else nan,
            "bottom": -comp("z_min", 2) if present["z_min"] else nan,
            "weight": np.full(t.shape, float(compaction["weight"].values)),
            "lateral": np.mean(lateral, axis=0) if lateral else nan}


def reactions(compaction, out, title=None):
    """Paper Figs. 4 (μ = 0) and 7 (μ = 0.3): vertical reactions R_top, R_bottom, the weight
    W and the mean lateral reaction (1/4)Σ|R_lateral| (N) against the compaction time (s)
    from ``compaction.nc``. Writes ``out``."""
    d = reaction_series(compaction)
    mu = _friction(compaction)
    if title is None and mu is not None:
        title = f"$\\mu$ = {mu:g}"
    with _figure("reactions") as fig:
        ax = fig.add_subplot()
        series = [("top", r"$R_{33}^{\mathrm{top}}$", COLORS[1], "-", 1.2),
                  ("bottom", r"$R_{33}^{\mathrm{bottom}}$", COLORS[0], "-", 1.2),
                  ("weight", r"$W$", "0.2", "--", 0.9),
                  ("lateral", r"$\frac{1}{4}\sum\,|R_{\mathrm{lateral}}|$", COLORS[2], "-", 1.2)]
        drawn = [k for k, *_ in series if not np.all(np.isnan(d[k]))]
        for key, label, color, ls, lw in series:
            if key in drawn:
                ax.plot(d["time"], d[key], color=color, ls=ls, lw=lw, label=label,
                        zorder=3 if key == "weight" else 2)
        ax.set_xlabel("time $t$ (s)")
        ax.set_ylabel("force (N)")
        ax.set_xlim(d["time"].min(), d["time"].max())
        lo = min(0.0, min(np.nanmin(d[k]) for k in drawn))
        hi = max(np.nanmax(d[k]) for k in drawn)
        # a little room below zero, so that a near-zero reaction is not hidden by the frame
        ax.set_ylim(lo - 0.03 * (hi - lo), hi + 0.08 * (hi - lo))
        ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=4, borderaxespad=0.2,
                  columnspacing=1.0, handlelength=1.6, title=title)
        _save(fig, out, _sources(compaction))


def normal_stress_series(compaction):
    """What :func:`normal_stresses` draws (Pa against ``time``, s): ``eq1`` (time, 3) the
    diagonal σ_11, σ_22, σ_33 of ``stress_eq1`` and ``eq2`` (time, 3) ``stress_eq2``."""
    _require(compaction, ("stress_eq1", "stress_eq2"), "normal_stresses")
    s1 = compaction["stress_eq1"].transpose("time", "i", "j").values
    s2 = compaction["stress_eq2"].transpose("time", "i").values
    return {"time": compaction["time"].values, "eq1": np.diagonal(s1, axis1=1, axis2=2).copy(),
            "eq2": s2}


def normal_stresses(compaction, out, title=None):
    """Paper Figs. 5 (μ = 0) and 8 (μ = 0.3): σ_11, σ_22, σ_33 (Pa) against time (s); Eq. 1
    thin lines, Eq. 2 bold lines, one colour per component. Writes ``out``."""
    d = normal_stress_series(compaction)
    mu = _friction(compaction)
    if title is None and mu is not None:
        title = f"$\\mu$ = {mu:g}"
    with _figure("normal_stresses") as fig:
        ax = fig.add_subplot()
        handles = []
        for k in range(3):
            c = COLORS[k]
            ax.plot(d["time"], d["eq2"][:, k], color=c, lw=2.4, alpha=0.55,
                    solid_capstyle="butt", zorder=2)
            ax.plot(d["time"], d["eq1"][:, k], color=c, lw=0.8, zorder=3)
            handles.append(Line2D([], [], color=c, lw=1.6, label=f"$\\sigma_{{{k + 1}{k + 1}}}$"))
        handles += [Line2D([], [], color="0.3", lw=0.8, label="Eq. (1)"),
                    Line2D([], [], color="0.3", lw=2.4, alpha=0.55, label="Eq. (2)")]
        ax.set_xlabel("time $t$ (s)")
        ax.set_ylabel("normal stress (Pa)")
        ax.set_xlim(d["time"].min(), d["time"].max())
        lo = min(d["eq1"].min(), d["eq2"].min())
        hi = max(d["eq1"].max(), d["eq2"].max())
        pad = 0.08 * (hi - lo) if hi > lo else 1.0
        ax.set_ylim(lo - pad, hi + pad)
        ax.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=5,
                  borderaxespad=0.2, columnspacing=1.0, handlelength=1.6, title=title)
        _save(fig, out, _sources(compaction))


# -- the stress field on the mid-section ---------------------------------------------------

def midsection(field):
    """What :func:`sigma33_midsection` draws: the grid plane ``y`` (m) nearest the middle of
    the grid (which spans the box wall to wall), its index ``iy``, coordinates ``x`` and ``z``
    (m) and ``sigma33`` (nz, nx) = σ_33 (Pa) on it."""
    _require(field, ("stress",), "sigma33_midsection")
    y = field["y"].values
    iy = int(np.argmin(np.abs(y - 0.5 * (y.min() + y.max()))))
    s = field["stress"].sel(i="z", j="z").isel(y=iy).transpose("z", "x").values
    return {"y": float(y[iy]), "iy": iy, "x": field["x"].values, "z": field["z"].values,
            "sigma33": s}


def _section_axes(ax, x, z, pad=0.0):
    ax.set_xlim(x.min() - pad, x.max() + pad)
    ax.set_ylim(z.min() - pad, z.max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("$x$ (m)")
    ax.set_ylabel("$z$ (m)")
    ax.xaxis.set_major_locator(ticker.MultipleLocator(0.2))
    ax.yaxis.set_major_locator(ticker.MultipleLocator(0.2))


def _levels(values, n):
    """About ``n`` round contour levels that cover ``values`` (a value beyond the outermost
    levels would be left unfilled)."""
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    if hi <= lo:
        hi = lo + max(1.0, abs(lo) * 1e-3)
    lv = ticker.MaxNLocator(nbins=n).tick_values(lo, hi)
    step = lv[1] - lv[0]
    if lv[0] > lo:
        lv = np.r_[lv[0] - step, lv]
    if lv[-1] < hi:
        lv = np.r_[lv, lv[-1] + step]
    return lv


def sigma33_midsection(field, out, title=None, levels=14, cmap=CMAP):
    """Paper Fig. 9: filled contours of σ_33 (Pa) on the vertical mid-section y = const of
    ``field.nc`` over x and z (m), equal aspect, colour bar in Pa. Writes ``out``."""
    d = midsection(field)
    if title is None:
        title = f"$\\sigma_{{33}}$ on $y$ = {d['y']:.3g} m"
    with _figure("sigma33_midsection", layout="compressed") as fig:
        ax = fig.add_subplot()
        lv = _levels(d["sigma33"], levels)
        cs = ax.contourf(d["x"], d["z"], d["sigma33"], levels=lv, cmap=cmap)
        ax.contour(d["x"], d["z"], d["sigma33"], levels=lv, colors="k", linewidths=0.25,
                   linestyles="solid", alpha=0.45)
        _section_axes(ax, d["x"], d["z"])
        cb = fig.colorbar(cs, ax=ax, aspect=25, pad=0.02)
        cb.set_label(r"$\sigma_{33}$ (Pa)")
        cb.ax.tick_params(labelsize=7, width=0.6, direction="out")
        cb.outline.set_linewidth(0.6)
        ax.set_title(title)
        _save(fig, out, _sources(field))


def trajectory_segments(field, target_segments=14):
    """What :func:`principal_trajectories` draws: on the mid-section plane (:func:`midsection`),
    every ``step``-th grid point in x and z (``step`` chosen for about ``target_segments``
    along x), ``x``/``z`` (nz_s, nx_s) the segment centres (m), ``u``/``w`` the x and z
    components of the σ_1 unit direction n_1 there, sign chosen so that w >= 0, and
    ``magnitude`` = |σ_1| (Pa). Also the full-resolution ``grid_x``, ``grid_z``, ``grid_u``,
    ``grid_w``, ``grid_magnitude`` (nz, nx) for streamlines."""
    _require(field, ("principal_direction", "principal_stress"), "principal_trajectories")
    m = midsection(field)
    n1 = field["principal_direction"].sel(principal=1).isel(y=m["iy"])
    u = n1.sel(i="x").transpose("z", "x").values
    w = n1.sel(i="z").transpose("z", "x").values
    flip = np.where(w < 0, -1.0, 1.0)
    u, w = u * flip, w * flip
    mag = np.abs(field["principal_stress"].sel(principal=1).isel(y=m["iy"])
                 .transpose("z", "x").values)
    x, z = m["x"], m["z"]
    step = max(1, int(round(len(x) / target_segments)))
    ix = np.arange(0, len(x), step)
    ix = ix + (len(x) - 1 - ix[-1]) // 2        # centre the subsample in x
    dz = np.median(np.diff(z)) if len(z) > 1 else 1.0
    dx = np.median(np.diff(x)) if len(x) > 1 else 1.0
    zstep = max(1, int(round(step * dx / dz)))
    iz = np.arange(0, len(z), zstep)
    iz = iz + (len(z) - 1 - iz[-1]) // 2
    X, Z = np.meshgrid(x[ix], z[iz])
    sub = np.ix_(iz, ix)
    return {"y": m["y"], "step": step, "ix": ix, "iz": iz, "x": X, "z": Z, "u": u[sub],
            "w": w[sub], "magnitude": mag[sub], "spacing": step * dx,
            "grid_x": x, "grid_z": z, "grid_u": u, "grid_w": w, "grid_magnitude": mag}


def principal_trajectories(field, out, title=None, style="segments", cmap=CMAP):
    """Paper Fig. 10: trajectories of σ_1 on the vertical mid-section of ``field.nc``:
    ``style="segments"`` draws the in-plane (x, z) projection of the unit direction n_1 as
    headless segments centred at subsampled grid points (length 0.8 of their spacing for a
    direction in the plane); ``style="streamlines"`` integrates the direction field (signs
    made to point up). Coloured by |σ_1| (Pa). Writes ``out``."""
    if style not in ("segments", "streamlines"):
        raise ValueError(f"style must be 'segments' or 'streamlines', got {style!r}")
    d = trajectory_segments(field)
    if title is None:
        title = f"trajectories of $\\sigma_1$ on $y$ = {d['y']:.3g} m"
    with _figure("principal_trajectories", layout="compressed") as fig:
        ax = fig.add_subplot()
        if style == "segments":
            L = 0.8 * d["spacing"]
            c = np.stack([d["x"].ravel(), d["z"].ravel()], axis=-1)
            v = 0.5 * L * np.stack([d["u"].ravel(), d["w"].ravel()], axis=-1)
            mag = d["magnitude"].ravel()
            lc = LineCollection(np.stack([c - v, c + v], axis=1), cmap=cmap, linewidths=1.1,
                                capstyle="round")
            lc.set_array(mag)
            ax.add_collection(lc)
            mappable = lc
        else:
            gx, gz = d["grid_x"], d["grid_z"]
            for name, c in (("x", gx), ("z", gz)):
                if len(c) > 2 and not np.allclose(np.diff(c), c[1] - c[0], rtol=1e-6):
                    raise ValueError(f"principal_trajectories: style='streamlines' needs an "
                                     f"evenly spaced {name} grid")
            sp = ax.streamplot(gx, gz, d["grid_u"], d["grid_w"], color=d["grid_magnitude"],
                               cmap=cmap, density=(0.7, 1.1), linewidth=0.7, arrowstyle="-")
            mappable = sp.lines
        # segments centred on the walls stay whole: the frame is the box plus half a segment
        _section_axes(ax, d["grid_x"], d["grid_z"], 0.45 * d["spacing"] if style == "segments"
                      else 0.0)
        ax.add_patch(Rectangle(
            (d["grid_x"].min(), d["grid_z"].min()), np.ptp(d["grid_x"]), np.ptp(d["grid_z"]),
            fill=False, lw=0.6, color="0.15"))
        cb = fig.colorbar(mappable, ax=ax, aspect=25, pad=0.02)
        cb.set_label(r"$|\sigma_1|$ (Pa)")
        cb.ax.tick_params(labelsize=7, width=0.6, direction="out")
        cb.outline.set_linewidth(0.6)
        ax.set_title(title)
        _save(fig, out, _sources(field))


# -- the sweep ---------------------------------------------------------------------------------

SWEEP_VARIABLES = ("shear_stress", "normal_anisotropy", "stress_ratio",
                   "lateral_weight_fraction", "solid_fraction")


def sweep_statistics(summary, variable, x, group):
    """Statistics of ``summary[variable]`` over seeds, per (group, x) pair of the case
    coordinates ``group`` and ``x`` (``"friction"`` or ``"count"``).

    Returns a list, one dict per distinct ``group`` value (ascending): ``group`` (value),
    ``x`` (distinct x values, ascending), ``mean``, ``low`` (min), ``high`` (max) and
    ``n`` (number of cases, i.e. seeds) at each x. NaN values are left out."""
    g = np.asarray(summary[group].values, float)
    xv = np.asarray(summary[x].values, float)
    val = np.asarray(summary[variable].values, float)
    out = []
    for gv in np.unique(g):
        sel = g == gv
        xs = np.unique(xv[sel])
        rows = {"group": float(gv), "x": xs, "mean": [], "low": [], "high": [], "n": []}
        for xx in xs:
            v = val[sel & (xv == xx)]
            v = v[np.isfinite(v)]
            rows["n"].append(len(v))
            rows["mean"].append(v.mean() if len(v) else np.nan)
            rows["low"].append(v.min() if len(v) else np.nan)
            rows["high"].append(v.max() if len(v) else np.nan)
        for k in ("mean", "low", "high", "n"):
            rows[k] = np.asarray(rows[k])
        out.append(rows)
    return out


def _sweep_panel(ax, stats, fmt_label):
    """Draw one sweep panel: mean with min-max bars where a point has several seeds, plain
    markers and lines otherwise. Returns True if any error bar was drawn."""
    bars = False
    markers = "osD^vP*X"
    for k, s in enumerate(stats):
        c, mk = COLORS[k % len(COLORS)], markers[k % len(markers)]
        ax.plot(s["x"], s["mean"], color=c, marker=mk, ms=3.5, lw=1.0, label=fmt_label(s["group"]))
        many = s["n"] > 1
        if np.any(many):
            bars = True
            ax.errorbar(s["x"][many], s["mean"][many],
                        yerr=[s["mean"][many] - s["low"][many], s["high"][many] - s["mean"][many]],
                        fmt="none", ecolor=c, elinewidth=0.7, capsize=2.0, capthick=0.7)
    return bars


def _x_ticks(ax, values, log=False):
    u = np.unique(values)
    if log:
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(ticker.NullFormatter())
    if len(u) <= 6:
        ax.set_xticks(u)
        ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        if log:
            ax.xaxis.set_minor_locator(ticker.NullLocator())
    if log:
        f = np.exp(0.06 * np.log(u.max() / u.min())) if len(u) > 1 else 2.0
        ax.set_xlim(u.min() / f, u.max() * f)
    else:
        span = u.max() - u.min() if len(u) > 1 else max(abs(u[0]), 0.5)
        ax.set_xlim(u.min() - 0.06 * span, u.max() + 0.06 * span)


def sweep_figures(summary, out_dir):
    """Figures of a sweep summary dataset (dim ``case``; coordinates ``friction``, ``count``,
    ``seed``; variables :data:`SWEEP_VARIABLES`): writes ``stress_vs_N.png``,
    ``walls_vs_mu.png`` and ``solid_fraction_vs_mu.png`` in ``out_dir`` and returns their
    paths."""
    _require(summary, ("friction", "count", "seed") + SWEEP_VARIABLES, "sweep_figures")
    os.makedirs(out_dir, exist_ok=True)
    src = _sources(summary)
    paths = []
    mu_label = lambda v: f"$\\mu$ = {v:g}"      # noqa: E731
    n_label = lambda v: f"$N$ = {v:g}"          # noqa: E731

    def two_panels(name, variables, ylabels, x, group, fmt, log):
        path = os.path.join(out_dir, f"{name}.png")
        with _figure(name) as fig:
            axes = fig.subplots(len(variables), 1, sharex=True, squeeze=False)[:, 0]
            bars = False
            for ax, var, yl in zip(axes, variables, ylabels):
                bars |= _sweep_panel(ax, sweep_statistics(summary, var, x, group), fmt)
                ax.set_ylabel(yl)
                _x_ticks(ax, summary[x].values, log)
                lo, hi = ax.get_ylim()
                if lo > 0 and var != "stress_ratio" and var != "solid_fraction":
                    ax.set_ylim(0.0, hi)
            axes[-1].set_xlabel("number of particles $N$" if x == "count"
                                else "friction coefficient $\\mu$")
            title = "mean over seeds; bars: min–max" if bars else None
            axes[0].legend(loc="lower center", bbox_to_anchor=(0.5, 1.0),
                           ncol=min(4, len(np.unique(summary[group].values))),
                           borderaxespad=0.2, columnspacing=1.0, handlelength=1.6,
                           title=title)
            _save(fig, path, src)
        paths.append(path)

    two_panels("stress_vs_N", ("shear_stress", "normal_anisotropy"),
               ("shear stress (Pa)", r"$(\sigma_{\max}-\sigma_{\min})/|\bar\sigma|$"),
               "count", "friction", mu_label, True)
    two_panels("walls_vs_mu", ("stress_ratio", "lateral_weight_fraction"),
               (r"$\bar\sigma_{\mathrm{lateral}}/\sigma_{33}$", r"$R_{\mathrm{lateral},z}/W$"),
               "friction", "count", n_label, False)
    two_panels("solid_fraction_vs_mu", ("solid_fraction",), ("solid fraction",),
               "friction", "count", n_label, False)
    return paths
