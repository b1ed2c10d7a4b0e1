"""Figures of the paper (Balevičius & Markauskas 2007, Figs. 2-10), drawn from the project's
datasets (docs/datasets.md; docs/physics.md, "Figures and the paper's values").

Every function takes xarray Datasets and an output path, writes one PNG atomically
(:func:`granular.plots.style._save`) and returns ``None``. Every number drawn comes from the
datasets passed in. The arrays a figure draws are computed by public helpers (``*_series``,
:func:`midsection`, :func:`trajectory_segments`, and
:func:`granular.plots.render3d.sphere_projection` for the 3-D views) so that they can be
checked against the datasets independently of the drawing.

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

The sweep's figures are :mod:`granular.plots.sweeps`; the style, sizes and writing
:mod:`granular.plots.style`; the 3-D views (orthographic, painter's algorithm)
:mod:`granular.plots.render3d`.
"""

import numpy as np
from matplotlib import colors as mcolors
from matplotlib import ticker
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from ..analysis import stress
from ..io import datasets
from .render3d import _FACES, VIEW, _box_bounds, _draw_axes3d, _draw_box, _draw_spheres, _fit_view
from .style import CMAP, COLORS, PARTICLE_COLOR, _figure, _friction, _require, _save, _sources

_LATERAL = ("x_min", "x_max", "y_min", "y_max")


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
    (N,) = Σ_{j≠i} |F_ij| (N, particle contacts,
    :func:`granular.analysis.stress.particle_force_sum`) and the box ``lower``/``upper``
    (m; walls where present, else the particles' extremes)."""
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

