"""Figures (granular.plots): each writes a readable PNG of the size it promises, draws the
datasets' numbers (checked against independent computations from the datasets), handles the
sweep with one and with several seeds, and writes atomically.

The datasets are small and synthetic, built with the project's own dataset constructors
(granular.io.datasets, granular.analysis.field), so the tests need no results/ folder and no
simulation.
"""

import json
import os
from types import SimpleNamespace

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np
import pytest
import xarray as xr
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure

from granular.analysis import field
from granular.io import datasets
from granular.model.scene import WALL_LABELS
from granular.plots import paper, render3d, style
from granular.plots import sweeps as sweep_plots

G = 9.81
BOX = (0.3, 0.2)                      # lateral walls at x = 0, 0.3 and y = 0, 0.2 (m)


# -- synthetic datasets ----------------------------------------------------------------------

def _state(rng, top=None, n_layers=3):
    """A small packing: particles on a 0.1 m lattice in the box with random contact forces
    between lattice neighbours and with the walls. ``top`` (m) adds a top wall."""
    xs, ys = np.arange(0.05, BOX[0], 0.1), np.arange(0.05, BOX[1], 0.1)
    zs = 0.05 + 0.1 * np.arange(n_layers)
    pos = np.array([(x, y, z) for z in zs for y in ys for x in xs], float)
    pos += rng.uniform(-0.005, 0.005, pos.shape)
    n = len(pos)
    radius = rng.uniform(0.030, 0.035, n)
    first, second, force, point = [], [], [], []
    for i in range(n):
        for j in range(i + 1, n):
            if np.linalg.norm(pos[i] - pos[j]) < 0.12:
                nrm = (pos[i] - pos[j]) / np.linalg.norm(pos[i] - pos[j])
                first.append(i)
                second.append(j)
                force.append(nrm * rng.uniform(0.5, 5.0) + rng.normal(0, 0.1, 3))
                point.append(pos[i] - radius[i] * nrm)
    labels = ["x_min", "x_max", "y_min", "y_max", "z_min"] + (["z_max"] if top else [])
    wall_pos = [0.0, BOX[0], 0.0, BOX[1], 0.0] + ([top] if top else [])
    for i in range(n):       # every bottom particle touches the floor
        if pos[i, 2] < 0.1:
            first.append(i)
            second.append(-1 - WALL_LABELS.index("z_min"))
            force.append(np.array([0.0, 0.0, rng.uniform(1.0, 3.0)]))
            point.append(pos[i] - [0, 0, radius[i]])
    s = {"position": pos, "velocity": np.zeros((n, 3)), "angular_velocity": np.zeros((n, 3)),
         "radius": radius, "mass": np.full(n, 0.05),
         "contact_first": np.array(first), "contact_second": np.array(second),
         "contact_force": np.array(force), "contact_point": np.array(point),
         "tangential_displacement": np.zeros((len(first), 3)),
         "wall_labels": labels, "wall_position": np.array(wall_pos),
         "wall_velocity": np.zeros((len(labels), 3)), "time": 0.0}
    return s


def _params(mu):
    return json.dumps({"contact": {"friction": mu}})


@pytest.fixture(scope="module")
def settled():
    rng = np.random.default_rng(3)
    state = _state(rng)
    snap = state["position"] + [0.0, 0.0, 0.4] + rng.normal(0, 0.01, state["position"].shape)
    result = SimpleNamespace(state=state, time=np.linspace(0, 2, 21),
                             kinetic_energy=np.geomspace(1, 1e-6, 21),
                             translational_energy=np.geomspace(0.9, 1e-7, 21),
                             snapshots={1.0: (1.0042, snap), 1.5: (1.5003, state["position"])},
                             dt=1e-4)
    ds = datasets.settle_dataset(result)
    ds.attrs.update(parameters=_params(0.3), dataset_id="0123456789abcdef")
    return ds


@pytest.fixture(scope="module")
def compaction():
    rng = np.random.default_rng(4)
    top0 = 0.3
    state = _state(rng, top=top0 - 0.01)
    nt = 11
    t = np.linspace(0.0, 1.0, nt)
    wf = np.zeros((nt, 6, 3))
    sign = {"x_min": -1, "x_max": 1, "y_min": -1, "y_max": 1, "z_min": -1, "z_max": 1}
    for w, label in enumerate(WALL_LABELS):
        axis = w // 2
        wf[:, w, axis] = sign[label] * rng.uniform(5, 20, nt)   # normal components
        wf[:, w, (axis + 1) % 3] = rng.normal(0, 1.0, nt)      # some wall friction
        wf[:, w, (axis + 2) % 3] = rng.normal(0, 1.0, nt)
    wpos = np.tile([0.0, BOX[0], 0.0, BOX[1], 0.0, np.nan], (nt, 1))
    wpos[:, 5] = top0 - 0.01 * t
    lower = np.zeros((nt, 3))
    upper = np.column_stack([np.full(nt, BOX[0]), np.full(nt, BOX[1]), wpos[:, 5]])
    s1 = rng.normal(-100, 10, (nt, 3, 3))
    result = SimpleNamespace(state=state, time=t, wall_force=wf, wall_position=wpos,
                             box_lower=lower, box_upper=upper, stress_eq1=s1,
                             kinetic_energy=np.full(nt, 1e-5), weight=0.9 * G, dt=1e-4)
    ds = datasets.compaction_dataset(result)
    ds.attrs.update(parameters=_params(0.0))
    return ds


@pytest.fixture(scope="module")
def field_ds():
    """A field whose σ_33 grows with depth and is largest in the middle of x, with shear that
    tilts σ_1 towards the walls (as the paper's Figs. 9 and 10)."""
    lx, ly, lz = np.linspace(0.05, 0.25, 4), np.linspace(0.05, 0.15, 3), np.linspace(0.05, 0.25, 5)
    X, Y, Z = np.meshgrid(lx, ly, lz, indexing="ij")
    s = np.zeros(X.shape + (3, 3))
    depth = 0.3 - Z
    s[..., 2, 2] = -1000 * depth * (1.2 - ((X - 0.15) / 0.15) ** 2)
    s[..., 0, 0] = s[..., 1, 1] = 0.5 * s[..., 2, 2]
    s[..., 0, 2] = s[..., 2, 0] = 200 * depth * (X - 0.15) / 0.15
    grid = field.grid_for_box([0, 0, 0], [BOX[0], BOX[1], 0.3], 0.02)
    return datasets.field_dataset(field.stress_field(lx, ly, lz, s, *grid))


def _summary(seeds):
    rng = np.random.default_rng(5)
    rows = [(mu, n, s) for mu in (0.0, 0.3) for n in (100, 200, 400) for s in seeds]
    mu, n, seed = (np.array(c) for c in zip(*rows))
    k = len(rows)
    var = lambda v, u: ("case", v, {"units": u})   # noqa: E731
    return xr.Dataset(
        {"shear_stress": var(50 / np.sqrt(n) + rng.uniform(0, 1, k), "Pa"),
         "normal_anisotropy": var(1 / np.sqrt(n) + 0.2 * mu + rng.uniform(0, 0.01, k), "1"),
         "stress_ratio": var(1 - mu + rng.uniform(0, 0.05, k), "1"),
         "lateral_weight_fraction": var(0.3 * mu + rng.uniform(0, 0.01, k), "1"),
         "solid_fraction": var(0.63 - 0.1 * mu + rng.uniform(0, 0.01, k), "1")},
        coords={"friction": ("case", mu), "count": ("case", n), "seed": ("case", seed)})


@pytest.fixture
def captured(monkeypatch):
    """Figures handed to ``granular.plots.style._save``, in order (still drawable after
    closing)."""
    figs = []
    real = style._save

    def save(fig, out, sources=""):
        figs.append(fig)
        return real(fig, out, sources)

    for module in (paper, sweep_plots):
        monkeypatch.setattr(module, "_save", save)
    return figs


def _check_png(path, name):
    assert os.path.getsize(path) > 0
    img = mpimg.imread(path)
    w, h = style.FIGSIZE[name]
    assert img.shape[:2] == (round(h * style.DPI), round(w * style.DPI))
    assert img.std() > 0.01          # not a blank canvas


# -- every figure writes a PNG of the promised size, and closes its figure -----------------

@pytest.mark.parametrize("name, make, data", [
    ("settling_snapshot", paper.settling_snapshot, "settled"),
    ("assembly", paper.assembly, "settled"),
    ("assembly", paper.assembly, "compaction"),
    ("reactions", paper.reactions, "compaction"),
    ("normal_stresses", paper.normal_stresses, "compaction"),
    ("sigma33_midsection", paper.sigma33_midsection, "field_ds"),
    ("principal_trajectories", paper.principal_trajectories, "field_ds"),
])
def test_figure_writes_png_of_expected_size(request, tmp_path, name, make, data):
    ds = request.getfixturevalue(data)
    out = tmp_path / "sub" / f"{name}.png"
    before = set(plt.get_fignums())
    assert make(ds, out) is None
    _check_png(out, name)
    assert set(plt.get_fignums()) == before
    assert sorted(os.listdir(out.parent)) == [out.name]     # no temporary file left


def test_streamlines_style(tmp_path, field_ds):
    out = tmp_path / "fig10.png"
    paper.principal_trajectories(field_ds, out, style="streamlines")
    _check_png(out, "principal_trajectories")
    with pytest.raises(ValueError, match="style"):
        paper.principal_trajectories(field_ds, tmp_path / "x.png", style="arrows")


# -- the numbers drawn are the datasets' ------------------------------------------------------

def test_reaction_series_from_wall_forces(compaction, captured, tmp_path):
    d = paper.reaction_series(compaction)
    wf = compaction["wall_force"]
    np.testing.assert_allclose(d["top"], wf.sel(wall="z_max", i="z"))
    np.testing.assert_allclose(d["bottom"], -wf.sel(wall="z_min", i="z"))
    lateral = np.mean([np.abs(wf.sel(wall=w, i=a).values)
                       for w, a in (("x_min", "x"), ("x_max", "x"), ("y_min", "y"),
                                    ("y_max", "y"))], axis=0)
    np.testing.assert_allclose(d["lateral"], lateral)
    np.testing.assert_allclose(d["weight"], float(compaction["weight"]))
    assert np.all(d["top"] > 0) and np.all(d["bottom"] > 0)      # magnitudes when loaded

    paper.reactions(compaction, tmp_path / "r.png")
    ax = captured[-1].axes[0]
    drawn = {ln.get_label(): ln.get_ydata() for ln in ax.get_lines()}
    assert len(drawn) == 4
    for key, label in (("top", "top"), ("bottom", "bottom"), ("weight", "W"),
                       ("lateral", "lateral")):
        (y,) = [v for k, v in drawn.items() if label in k]
        np.testing.assert_allclose(y, d[key])
    np.testing.assert_allclose(ax.get_lines()[0].get_xdata(), compaction["time"])
    assert "(N)" in ax.get_ylabel() and "(s)" in ax.get_xlabel()
    assert "0" in ax.get_legend().get_title().get_text()          # μ = 0 from parameters


def test_normal_stresses_draw_eq1_thin_and_eq2_bold(compaction, captured, tmp_path):
    d = paper.normal_stress_series(compaction)
    for k, a in enumerate("xyz"):
        np.testing.assert_allclose(d["eq1"][:, k], compaction["stress_eq1"].sel(i=a, j=a))
        np.testing.assert_allclose(d["eq2"][:, k], compaction["stress_eq2"].sel(i=a))
    paper.normal_stresses(compaction, tmp_path / "s.png")
    ax = captured[-1].axes[0]
    lines = ax.get_lines()
    assert len(lines) == 6
    for k in range(3):
        bold, thin = lines[2 * k], lines[2 * k + 1]
        assert bold.get_linewidth() > 2 * thin.get_linewidth()
        assert bold.get_color() == thin.get_color()
        np.testing.assert_allclose(thin.get_ydata(), d["eq1"][:, k])
        np.testing.assert_allclose(bold.get_ydata(), d["eq2"][:, k])
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("Eq. (1)" in s for s in labels) and any("Eq. (2)" in s for s in labels)
    assert "(Pa)" in ax.get_ylabel()


def test_assembly_colours_by_force_sum(settled, captured, tmp_path):
    d = paper.assembly_series(settled)
    # independent Σ_j |F_ij| over particle-particle contacts
    expect = np.zeros(settled.sizes["particle"])
    for a, b, f in zip(settled["contact_first"].values, settled["contact_second"].values,
                       settled["contact_force"].values):
        if b >= 0:
            expect[a] += np.linalg.norm(f)
            expect[b] += np.linalg.norm(f)
    np.testing.assert_allclose(d["force_sum"], expect)
    np.testing.assert_allclose(d["position"], settled["position"])
    # settled state: no top wall, the box reaches the top of the highest particle
    top = (settled["position"].sel(i="z") + settled["radius"]).max()
    np.testing.assert_allclose(d["upper"], [BOX[0], BOX[1], float(top)])

    paper.assembly(settled, tmp_path / "a.png")
    fig = captured[-1]
    ax = fig.axes[0]
    (coll,) = [c for c in ax.collections if isinstance(c, EllipseCollection)]
    proj = render3d.sphere_projection(d["position"], d["radius"])
    k = len(render3d._SHADES)
    np.testing.assert_allclose(coll.get_widths()[::k], 2 * proj["r"])   # true relative size
    np.testing.assert_allclose(coll.get_offsets()[::k], proj["xy"])
    cax = fig.axes[1]                                        # the colour bar, N
    np.testing.assert_allclose(cax.get_xlim(), (expect.min(), expect.max()))
    assert "(N)" in cax.get_xlabel()
    assert ax.get_title() == "$\\mu$ = 0.3"
    # the rim of each sphere is its viridis colour of Σ|F| over [min, max], darkened
    cmap = plt.get_cmap(style.CMAP)
    rgb = cmap((expect[proj["order"]] - expect.min()) / np.ptp(expect))[:, :3]
    np.testing.assert_allclose(coll.get_facecolors()[::k, :3], rgb * render3d._SHADES[0][1])


def test_sphere_projection_is_orthographic_and_far_to_near():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 1, (50, 3))
    r = rng.uniform(0.01, 0.05, 50)
    p = render3d.sphere_projection(pos, r)
    eye, right, up = render3d.camera()
    assert np.all(np.diff(p["depth"]) >= 0)
    np.testing.assert_allclose(p["depth"], pos[p["order"]] @ eye)
    np.testing.assert_allclose(p["r"], r[p["order"]])
    # screen distances equal 3-D distances for displacements perpendicular to the eye
    d = np.cross(eye, [0.3, -0.2, 0.5])
    a = render3d.project(np.array([pos[0], pos[0] + d]))[0]
    assert np.linalg.norm(a[1] - a[0]) == pytest.approx(np.linalg.norm(d))
    np.testing.assert_allclose([eye @ right, eye @ up, right @ up], 0, atol=1e-12)
    # the sphere nearest the viewer is drawn last
    assert p["order"][-1] == np.argmax(pos @ eye)


def test_snapshot_uses_first_requested_time(settled, captured, tmp_path):
    d = paper.snapshot_series(settled)
    assert d["requested"] == 1.0 and d["time"] == pytest.approx(1.0042)
    snap = settled["snapshot_position"].sel(snapshot=1.0).values
    np.testing.assert_allclose(d["position"], snap)
    np.testing.assert_allclose(d["upper"][2], (snap[:, 2] + settled["radius"].values).max())
    np.testing.assert_allclose(d["upper"][:2], BOX)
    np.testing.assert_allclose(d["lower"], 0.0)
    paper.settling_snapshot(settled, tmp_path / "f2.png")
    ax = captured[-1].axes[0]
    assert "1" in ax.get_title() and "s" in ax.get_title()
    assert f"{1.0042:.3g}" in ax.get_title()
    (coll,) = [c for c in ax.collections if isinstance(c, EllipseCollection)]
    proj = render3d.sphere_projection(snap, settled["radius"].values)
    np.testing.assert_allclose(coll.get_offsets()[::len(render3d._SHADES)], proj["xy"])
    labels = {t.get_text() for t in ax.texts}
    assert {"x (m)", "y (m)", "z (m)"} <= labels


def test_midsection_is_the_middle_plane(field_ds, captured, tmp_path):
    d = paper.midsection(field_ds)
    y = field_ds["y"].values
    assert d["y"] == pytest.approx(y[np.argmin(np.abs(y - 0.5 * BOX[1]))])
    np.testing.assert_allclose(
        d["sigma33"], field_ds["stress"].sel(i="z", j="z", y=d["y"]).transpose("z", "x"))
    paper.sigma33_midsection(field_ds, tmp_path / "f9.png")
    fig = captured[-1]
    ax = fig.axes[0]
    cs = ax.collections[0]
    levels = cs.levels
    assert levels[0] <= d["sigma33"].min() and levels[-1] >= d["sigma33"].max()
    assert ax.get_aspect() == 1.0
    assert "(Pa)" in fig.axes[1].get_ylabel()
    assert "(m)" in ax.get_xlabel() and "(m)" in ax.get_ylabel()


def test_trajectory_segments_follow_sigma1(field_ds, captured, tmp_path):
    d = paper.trajectory_segments(field_ds)
    n1 = field_ds["principal_direction"].sel(principal=1, y=d["y"])
    for a in range(d["x"].shape[0]):
        for b in range(d["x"].shape[1]):
            p = dict(x=d["x"][a, b], z=d["z"][a, b])
            v = n1.sel(**p).values                     # (i,) unit vector
            sgn = 1 if v[2] >= 0 else -1
            assert d["u"][a, b] == pytest.approx(sgn * v[0])
            assert d["w"][a, b] == pytest.approx(sgn * v[2])
            s1 = field_ds["principal_stress"].sel(principal=1, y=d["y"], **p)
            assert d["magnitude"][a, b] == pytest.approx(abs(float(s1)))
    assert np.all(d["w"] >= 0)
    paper.principal_trajectories(field_ds, tmp_path / "f10.png")
    ax = captured[-1].axes[0]
    (lc,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    seg = np.array(lc.get_segments())
    np.testing.assert_allclose(seg.mean(axis=1), np.column_stack([d["x"].ravel(),
                                                                   d["z"].ravel()]))
    dirs = seg[:, 1] - seg[:, 0]
    np.testing.assert_allclose(dirs / (0.8 * d["spacing"]),
                               np.column_stack([d["u"].ravel(), d["w"].ravel()]), atol=1e-12)
    np.testing.assert_allclose(lc.get_array(), d["magnitude"].ravel())


# -- the sweep -----------------------------------------------------------------------------

@pytest.mark.parametrize("seeds", [(1,), (1, 2, 3)])
def test_sweep_figures(tmp_path, captured, seeds):
    summary = _summary(seeds)
    paths = sweep_plots.sweep_figures(summary, tmp_path / "sweep")
    names = ["stress_vs_N", "walls_vs_mu", "solid_fraction_vs_mu"]
    assert [os.path.basename(p) for p in paths] == [f"{n}.png" for n in names]
    for p, n in zip(paths, names):
        _check_png(p, n)
    assert plt.get_fignums() == []

    stats = sweep_plots.sweep_statistics(summary, "shear_stress", "count", "friction")
    df = summary.to_dataframe()
    for s in stats:
        sub = df[df["friction"] == s["group"]].groupby("count")["shear_stress"]
        np.testing.assert_allclose(s["x"], sub.mean().index)
        np.testing.assert_allclose(s["mean"], sub.mean())
        np.testing.assert_allclose(s["low"], sub.min())
        np.testing.assert_allclose(s["high"], sub.max())
        assert np.all(s["n"] == len(seeds))

    fig = captured[0]                   # stress_vs_N
    top = fig.axes[0]
    assert top.get_xscale() == "log"
    lines = [ln for ln in top.get_lines() if ln.get_label().startswith("$\\mu$")]
    assert len(lines) == 2
    for ln, s in zip(lines, stats):
        np.testing.assert_allclose(ln.get_xdata(), s["x"])
        np.testing.assert_allclose(ln.get_ydata(), s["mean"])
    bars = [c for c in top.collections if isinstance(c, LineCollection)]
    title = top.get_legend().get_title().get_text()
    if len(seeds) == 1:
        assert bars == [] and "min" not in title
    else:
        assert len(bars) == 2 and "min–max" in title
        for bar, s in zip(bars, stats):
            seg = np.array(bar.get_segments())
            np.testing.assert_allclose(seg[:, 0, 1], s["low"])
            np.testing.assert_allclose(seg[:, 1, 1], s["high"])
    walls = captured[1].axes
    assert [ax.get_xscale() for ax in walls] == ["linear", "linear"]
    assert len([ln for ln in walls[0].get_lines() if ln.get_label().startswith("$N$")]) == 3


def test_sweep_figures_names_missing_variables(tmp_path):
    with pytest.raises(ValueError, match="solid_fraction"):
        sweep_plots.sweep_figures(_summary((1,)).drop_vars("solid_fraction"), tmp_path)


# -- atomic writes ---------------------------------------------------------------------------

def test_failed_save_leaves_nothing(compaction, tmp_path, monkeypatch):
    out = tmp_path / "fig4.png"

    def broken(self, fname, *args, **kwargs):
        with open(fname, "wb") as fh:
            fh.write(b"\x89PNG partial")
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(OSError, match="disk full"):
        paper.reactions(compaction, out)
    assert os.listdir(tmp_path) == []
    assert plt.get_fignums() == []

    out.write_bytes(b"previous figure")
    with pytest.raises(OSError):
        paper.normal_stresses(compaction, out)
    assert out.read_bytes() == b"previous figure"
    assert os.listdir(tmp_path) == ["fig4.png"]
