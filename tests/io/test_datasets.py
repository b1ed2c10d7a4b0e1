"""Tests for granular.io.datasets: the dataset contract of docs/datasets.md (variables, dims,
attributes, provenance), atomic writes, refusals of damaged or foreign files, state round trips
and the sign convention of contact rows."""

import json
import os
from datetime import datetime

import numpy as np
import pytest
import xarray as xr

import granular
from granular.engine.engine import Engine
from granular.io import datasets, variables
from granular.model import generate
from granular.model.scene import WALL_LABELS, Scene
from granular.pipeline import simulation

import scenes

# A tiny frictional scene that settles in about 2 s of simulated time (well under a second).
TINY = scenes.tiny(snapshot_times=(0.5,))

STATE_VARS = {
    "position": ("particle", "i"), "velocity": ("particle", "i"),
    "angular_velocity": ("particle", "i"), "radius": ("particle",), "mass": ("particle",),
    "contact_first": ("contact",), "contact_second": ("contact",),
    "contact_force": ("contact", "i"), "contact_point": ("contact", "i"),
    "tangential_displacement": ("contact", "i"),
}
COMPACTION_VARS = {
    "wall_force": ("time", "wall", "i"), "stress_eq1": ("time", "i", "j"),
    "stress_eq2": ("time", "i"), "top_wall_z": ("time",), "vertical_strain": ("time",),
    "equilibrium_error": ("time",),
}
GLOBAL_ATTRS = ("Conventions", "title", "granular_version", "dataset_id", "parents",
                "parameters", "created", "history")


@pytest.fixture(scope="module")
def scene():
    return Scene.from_mapping(TINY)


@pytest.fixture(scope="module")
def files(scene, tmp_path_factory):
    """initial.nc -> settled.nc -> compaction.nc of the tiny scene, and their dataset ids."""
    d = tmp_path_factory.mktemp("pipeline")
    paths = {k: d / f"{k}.nc" for k in ("initial", "settled", "compaction")}
    ids = {"initial": simulation.run_generate(scene, paths["initial"])}
    ids["settled"] = simulation.run_settle(scene, paths["settled"], initial=paths["initial"])
    ids["compaction"] = simulation.run_compact(scene, paths["settled"], paths["compaction"])
    return paths, ids


def check_variables(ds, expected):
    for name, dims in expected.items():
        assert name in ds.variables, f"missing variable {name!r}"
        assert ds[name].dims == dims, f"{name}: dims {ds[name].dims}, expected {dims}"


def check_units_and_long_names(ds):
    for name, var in ds.variables.items():
        if var.dtype.kind in "US" or var.dtype == object:
            continue                  # label coordinates (i, j, wall)
        for attr in ("units", "long_name"):
            value = var.attrs.get(attr)
            assert isinstance(value, str) and value, f"{name} has no {attr!r}"


def check_labels(ds):
    assert list(ds["i"].values) == ["x", "y", "z"]
    if "j" in ds.dims:
        assert list(ds["j"].values) == ["x", "y", "z"]
    if "wall" in ds.dims:
        assert list(ds["wall"].values) == list(WALL_LABELS)
        assert list(WALL_LABELS) == ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"]


# ------------------------------------------------------------------------- contract


def test_initial_file_contract(files):
    """initial.nc has the state variables with the contract's dims, units and long names."""
    ds = datasets.open_dataset(files[0]["initial"])
    check_variables(ds, STATE_VARS)
    check_units_and_long_names(ds)
    check_labels(ds)
    assert ds.sizes["particle"] == 12


def test_settled_file_contract(files):
    """settled.nc adds kinetic_energy(time), its translational part (no larger) and the
    snapshot positions at the requested time."""
    ds = datasets.open_dataset(files[0]["settled"])
    check_variables(ds, {**STATE_VARS, "kinetic_energy": ("time",),
                         "translational_energy": ("time",)})
    assert (ds["translational_energy"] <= ds["kinetic_energy"] * (1 + 1e-12)).all()
    check_units_and_long_names(ds)
    check_labels(ds)
    assert ds["time"].dtype.kind == "f" and ds["time"].attrs["units"] == "s"
    assert ds["time"].values[0] == 0.0 and (np.diff(ds["time"].values) > 0).all()
    assert (ds["kinetic_energy"].values >= 0).all()
    snap = ds["snapshot_position"]
    assert snap.dims[-2:] == ("particle", "i")
    k = int(np.flatnonzero(np.isclose(ds[snap.dims[0]].values, 0.5))[0])
    assert abs(float(ds["snapshot_time"].values[k]) - 0.5) < 0.011     # one sample interval
    assert not np.allclose(snap.values[k], ds["position"].values)     # mid-fall, not the end


def test_compaction_file_contract(files):
    """compaction.nc has the time series of the contract table and the final state."""
    ds = datasets.open_dataset(files[0]["compaction"])
    check_variables(ds, {**STATE_VARS, **COMPACTION_VARS})
    check_units_and_long_names(ds)
    check_labels(ds)


@pytest.mark.parametrize("which, section", [("initial", "state"), ("settled", "settle"),
                                            ("compaction", "compaction")])
def test_files_carry_the_table_of_variables(files, which, section):
    """Every variable of a stage file has the dims, units and long name of the one table
    (granular.io.variables), looked up in its section."""
    ds = datasets.open_dataset(files[0][which])
    labelled = [n for n, v in ds.variables.items() if v.attrs]
    assert set(labelled) == set(ds.variables) - {"i", "j", "wall"}
    for name in labelled:
        entry = variables.entry(name, section)
        assert ds[name].dims == entry.dims, name
        assert {k: ds[name].attrs[k] for k in ("units", "long_name")} == \
            variables.attributes(name, section), name


def test_table_of_variables_is_consistent():
    """The table: tuples of dimension names, UDUNITS strings (empty for text), one meaning
    per key; a name with several meanings has only section keys, in the known sections."""
    sections = {"state", "settle", "compaction", "trajectory", "spheres", "field", "sweep",
                "paper", "ensemble", "sensitivity", "analytic", "stability", "janssen",
                "engines", "structure", "wall_share", "box_fit"}
    names = {}
    for key, entry in variables.VARIABLES.items():
        assert isinstance(entry.dims, tuple) and all(isinstance(d, str) for d in entry.dims)
        assert isinstance(entry.units, str) and entry.long_name, key
        section, _, name = key.rpartition(":")
        assert section in sections | {""}, key
        names.setdefault(name, []).append(section)
    for name, where in names.items():
        assert len(where) == 1 or "" not in where, f"{name} has a bare key and section keys"
    for rows, section in ((variables.ANALYTIC_ROWS, "analytic"),
                          (variables.ANALYTIC_FITS, "analytic"),
                          (variables.STABILITY_FIELDS, "stability")):
        for name in rows:
            variables.entry(name, section)
    with pytest.raises(KeyError, match="nowhere"):
        variables.entry("nowhere", "state")


def test_variable_attributes():
    """variable() gives the table's dims and attributes; text variables carry no units;
    templated long names take the writer's settings; dims may be overridden."""
    v = variables.variable("position", np.zeros((2, 3)))
    assert v.dims == ("particle", "i") and v.attrs == {"units": "m",
                                                       "long_name": "particle centre"}
    t = variables.variable("position", np.zeros((4, 2, 3)), dims=("time", "particle", "i"))
    assert t.dims == ("time", "particle", "i") and t.attrs == v.attrs
    text = variables.variable("case", np.array(["a"], dtype=object), dataset="analytic")
    assert "units" not in text.attrs and text.attrs["long_name"]
    order = variables.attributes("order", fit_max_fraction=0.02)["long_name"]
    assert "0.02" in order and "{" not in order
    assert variables.attributes("time", "settle") != variables.attributes("time", "compaction")


def test_compaction_file_wall_series(files, scene):
    """compaction.nc: the top wall moves at compact.velocity and wall_force is by label."""
    ds = datasets.open_dataset(files[0]["compaction"])
    t = ds["time"].values
    z = ds["top_wall_z"].values
    assert t[0] == 0.0 and len(t) == 6
    np.testing.assert_allclose(z - z[0], scene.compact.velocity * t, rtol=0, atol=1e-14)
    wf = ds["wall_force"].sel(wall="z_min", i="z").values
    weight = ds["mass"].values.sum() * 9.81
    assert (wf < 0).all() and abs(wf[0] + weight) < 0.05 * weight     # the floor carries the weight


@pytest.mark.parametrize("which", ["initial", "settled", "compaction"])
def test_global_attributes(files, which, scene):
    """Every file carries Conventions, title, granular_version, dataset_id, parents,
    parameters, created, history."""
    paths, ids = files
    ds = datasets.open_dataset(paths[which])
    for attr in GLOBAL_ATTRS:
        assert attr in ds.attrs, f"{which}: missing global attribute {attr!r}"
    assert ds.attrs["Conventions"].startswith("CF")
    assert ds.attrs["title"]
    assert ds.attrs["granular_version"] == granular.__version__
    assert ds.attrs["dataset_id"] == ids[which]
    assert ds.attrs["history"]
    params = json.loads(ds.attrs["parameters"])
    assert isinstance(params, dict) and params
    datetime.fromisoformat(ds.attrs["created"])
    if which == "initial":
        assert params["particles"]["count"] == 12
    if which == "settled":
        assert params["settle"]["kinetic_energy_threshold"] == 1e-5
    if which == "compaction":
        assert params["compact"]["duration"] == 0.05


def test_parents_chain(files):
    """settled's parents hold initial's id; compaction's parents hold settled's id."""
    paths, ids = files
    settled = datasets.open_dataset(paths["settled"])
    compaction = datasets.open_dataset(paths["compaction"])
    assert ids["initial"] in settled.attrs["parents"]
    assert ids["settled"] in compaction.attrs["parents"]
    assert ids["initial"] not in compaction.attrs["parents"]
    assert len({ids["initial"], ids["settled"], ids["compaction"]}) == 3


def test_dataset_id_same_parameters_same_id(scene, tmp_path):
    """The same scene written twice gives the same dataset_id; a changed parameter another."""
    a = simulation.run_generate(scene, tmp_path / "a.nc")
    b = simulation.run_generate(scene, tmp_path / "b.nc")
    assert a == b
    c = simulation.run_generate(scene.updated({"particles": {"seed": 2}}), tmp_path / "c.nc")
    d = simulation.run_generate(scene.updated({"material": {"density": 501.0}}), tmp_path / "d.nc")
    assert len({a, c, d}) == 3
    assert datasets.open_dataset(tmp_path / "c.nc").attrs["dataset_id"] == c


def test_dataset_id_depends_on_parameters_and_parents():
    """dataset_id: deterministic, key-order free, changed by any parameter, parent or stage."""
    p = {"a": 1, "b": {"c": [1.0, 2.0], "d": None}}
    q = {"b": {"d": None, "c": [1.0, 2.0]}, "a": 1}
    base = datasets.dataset_id("settle", p, ["abc"])
    assert base == datasets.dataset_id("settle", q, ["abc"])
    assert base == datasets.dataset_id("settle", p, ("abc",))
    assert base != datasets.dataset_id("settle", {**p, "a": 2}, ["abc"])
    assert base != datasets.dataset_id("settle", {"a": 1, "b": {"c": [1.0, 2.5], "d": None}},
                                       ["abc"])
    assert base != datasets.dataset_id("settle", p, ["abd"])
    assert base != datasets.dataset_id("settle", p, [])
    assert base != datasets.dataset_id("compact", p, ["abc"])


# ------------------------------------------------------------------------ atomic writes


def small_dataset():
    return xr.Dataset({"v": (("particle",), np.arange(5.0), {"units": "m", "long_name": "v"})})


def failing_to_netcdf(monkeypatch):
    """Make Dataset.to_netcdf write half a file to its target and then fail."""
    def broken(self, path=None, *args, **kwargs):
        with open(path, "wb") as f:
            f.write(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)
        raise OSError("simulated: disk full while writing")
    monkeypatch.setattr(xr.Dataset, "to_netcdf", broken)


def test_write_is_atomic_new_file(tmp_path, monkeypatch):
    """A write that fails midway leaves no file at the target and no temporary file behind."""
    failing_to_netcdf(monkeypatch)
    target = tmp_path / "out.nc"
    with pytest.raises(OSError, match="disk full"):
        datasets.write(small_dataset(), target, "generate", {"x": 1})
    assert not target.exists()
    assert os.listdir(tmp_path) == []


def test_write_is_atomic_existing_file(tmp_path, monkeypatch):
    """A failed rewrite keeps the previous complete file intact and readable."""
    target = tmp_path / "out.nc"
    did = datasets.write(small_dataset(), target, "generate", {"x": 1})
    before = target.read_bytes()
    failing_to_netcdf(monkeypatch)
    with pytest.raises(OSError):
        datasets.write(small_dataset(), target, "generate", {"x": 2})
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["out.nc"]
    assert datasets.open_dataset(target).attrs["dataset_id"] == did


def test_write_creates_folder_and_reads_back(tmp_path):
    """write makes missing folders, and open_dataset reads back data and attributes."""
    target = tmp_path / "deep" / "er" / "out.nc"
    did = datasets.write(small_dataset(), target, "generate", {"x": 1}, parents=("p1", "p2"))
    ds = datasets.open_dataset(target)
    np.testing.assert_array_equal(ds["v"].values, np.arange(5.0))
    assert ds.attrs["dataset_id"] == did
    assert "p1" in ds.attrs["parents"] and "p2" in ds.attrs["parents"]
    assert json.loads(ds.attrs["parameters"]) == {"x": 1}
    assert os.listdir(target.parent) == ["out.nc"]


# ---------------------------------------------------------------------- bad input files


def test_concat_of_files_writes_every_value_as_read(tmp_path):
    """Files joined by :func:`datasets.concat` and written again keep each file's values: the
    first file's float32 and 2-character strings do not cast or cut the second's."""
    first = xr.Dataset({"name": ("case", np.array(["ab"], dtype="S2")),
                        "x": ("case", np.array([1.5], np.float32))})
    second = xr.Dataset({"name": ("case", np.array(["abcdef"], dtype=object)),
                         "x": ("case", np.array([0.1]))})
    ids = [datasets.write(first, tmp_path / "a.nc", "test", {"n": 1}),
           datasets.write(second, tmp_path / "b.nc", "test", {"n": 2})]
    loaded = [datasets.open_dataset(tmp_path / f, "test") for f in ("a.nc", "b.nc")]
    joined = datasets.concat(loaded, "case")
    assert all(v.encoding == {} for v in joined.variables.values())
    datasets.write(joined, tmp_path / "joined.nc", "test-joined", {}, ids)
    back = datasets.open_dataset(tmp_path / "joined.nc", "test-joined")
    assert back["x"].values.tolist() == [1.5, 0.1]          # 0.1 exactly, not float32's
    assert [str(n, "ascii") if isinstance(n, bytes) else n
            for n in back["name"].values] == ["ab", "abcdef"]
    assert back.attrs["parents"] == " ".join(ids)


def test_open_truncated_file_names_it(files, tmp_path):
    """A real dataset cut in half raises DatasetError naming the file."""
    data = files[0]["settled"].read_bytes()
    bad = tmp_path / "truncated.nc"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(datasets.DatasetError) as info:
        datasets.open_dataset(bad)
    assert str(bad) in str(info.value)


def test_open_empty_and_garbage_files(tmp_path):
    """An empty file and a text file raise DatasetError naming the file."""
    for name, content in (("empty.nc", b""), ("text.nc", b"this is not netCDF\n" * 10)):
        bad = tmp_path / name
        bad.write_bytes(content)
        with pytest.raises(datasets.DatasetError) as info:
            datasets.open_dataset(bad)
        assert str(bad) in str(info.value)


def test_open_foreign_netcdf_names_it(tmp_path):
    """A valid netCDF file not written by granular raises DatasetError naming the file."""
    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"position": (("particle", "i"), np.zeros((3, 3)))}).to_netcdf(foreign)
    with pytest.raises(datasets.DatasetError) as info:
        datasets.open_dataset(foreign)
    assert str(foreign) in str(info.value)


def test_open_missing_file_names_it(tmp_path):
    """A missing file raises DatasetError naming it."""
    missing = tmp_path / "nowhere.nc"
    with pytest.raises(datasets.DatasetError) as info:
        datasets.open_dataset(missing)
    assert str(missing) in str(info.value)


def test_open_wrong_stage_names_it(files):
    """Asking for a stage the file is not raises DatasetError naming the file."""
    path = files[0]["initial"]
    with pytest.raises(datasets.DatasetError) as info:
        datasets.open_dataset(path, "settle")
    assert str(path) in str(info.value)
    datasets.open_dataset(path, "generate")
    datasets.open_dataset(files[0]["settled"], ("generate", "settle"))


# ----------------------------------------------------------------------- round trips


@pytest.fixture(scope="module")
def moving_state(scene):
    """A frictional state mid-settle: contacts with tangential history, particles moving."""
    eng = Engine(scene, generate.particles(scene))
    eng.run(0.6, 0.6)
    state = eng.full_state()
    assert len(state["contact_first"]) > 5
    assert np.abs(state["tangential_displacement"]).max() > 0
    assert (state["contact_second"] < 0).any() and (state["contact_second"] >= 0).any()
    return state


def test_state_round_trip(moving_state, tmp_path):
    """state_dataset -> write -> open_dataset -> state_from_dataset gives the same arrays."""
    path = tmp_path / "state.nc"
    datasets.write(datasets.state_dataset(moving_state), path, "settle", {"k": 1})
    back = datasets.state_from_dataset(datasets.open_dataset(path))
    for key in datasets.STATE_VARIABLES:
        np.testing.assert_array_equal(back[key], moving_state[key], err_msg=key)
        assert back[key].dtype.kind == np.asarray(moving_state[key]).dtype.kind, key
    assert list(back["wall_labels"]) == list(moving_state["wall_labels"])
    np.testing.assert_array_equal(back["wall_position"], moving_state["wall_position"])


def test_state_round_trip_restores_history_in_engine(moving_state, scene, tmp_path):
    """An Engine made from a saved state has the same contacts, forces and tangential history."""
    path = tmp_path / "state.nc"
    datasets.write(datasets.state_dataset(moving_state), path, "settle", {"k": 1})
    back = datasets.state_from_dataset(datasets.open_dataset(path))
    contacts = Engine(scene, back).contacts()
    for key in ("contact_first", "contact_second", "contact_point"):
        np.testing.assert_array_equal(contacts[key], moving_state[key], err_msg=key)
    np.testing.assert_allclose(contacts["tangential_displacement"],
                               moving_state["tangential_displacement"], rtol=1e-12, atol=1e-15)
    # Sticking contacts: the same forces. Sliding ones: the saved xi is the spring held at
    # the Coulomb cap of this state, while the running engine's force came from its history
    # before that rescaling (held at the cap of the last step's predicted state), so the
    # force's direction, -k_t xi - c_t v_t, moves by a part of the (small) dashpot term;
    # both stay on the cap. A lost or sign-flipped history would change forces by O(1).
    f0, f1 = moving_state["contact_force"], contacts["contact_force"]
    n = moving_state["position"][moving_state["contact_first"]] - moving_state["contact_point"]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    fn0, fn1 = (f0 * n).sum(axis=1), (f1 * n).sum(axis=1)
    ft0 = np.linalg.norm(f0 - fn0[:, None] * n, axis=1)
    ft1 = np.linalg.norm(f1 - fn1[:, None] * n, axis=1)
    np.testing.assert_allclose(fn1, fn0, rtol=1e-12, atol=1e-15)
    sliding = ft0 >= (1.0 - 1e-9) * scene.contact.friction * np.abs(fn0)
    assert sliding.any() and not sliding.all()
    np.testing.assert_allclose(f1[~sliding], f0[~sliding], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ft1[sliding], scene.contact.friction * np.abs(fn1[sliding]),
                               rtol=1e-9)
    assert np.abs(f1 - f0).max() < 1e-4 * np.abs(f0).max()


def test_state_from_foreign_dataset_refused():
    """state_from_dataset on a dataset without the state variables raises DatasetError."""
    with pytest.raises(datasets.DatasetError):
        datasets.state_from_dataset(xr.Dataset({"position": (("particle", "i"), np.zeros((2, 3)))}))


# ---------------------------------------------------------------- contact sign convention


def test_contact_rows_balance_gravity_in_a_settled_state(files):
    """Settled: per particle, force on first (+) and on second (-) of the rows plus m g is ~0."""
    ds = datasets.open_dataset(files[0]["settled"])
    s = datasets.state_from_dataset(ds)
    first, second, f = s["contact_first"], s["contact_second"], s["contact_force"]
    total = np.zeros_like(s["position"])
    np.add.at(total, first, f)
    pair = second >= 0
    np.add.at(total, second[pair], -f[pair])
    weight = s["mass"][:, None] * np.array([0.0, 0.0, -9.81])
    residual = total + weight
    mg = s["mass"] * 9.81
    assert (np.linalg.norm(residual, axis=1) < 0.05 * mg).all(), (
        np.linalg.norm(residual, axis=1) / mg)
    # every particle rests on something, and a wrong sign would leave about 2 m g
    assert np.isin(np.arange(len(mg)), first[~pair]).any()
    assert abs(residual.sum(axis=0)).max() < 0.01 * mg.sum()


def test_wall_rows_match_wall_forces(files):
    """Wall rows: the forces on the particles from wall w sum to minus the force on wall w."""
    ds = datasets.open_dataset(files[0]["settled"])
    second = ds["contact_second"].values
    f = ds["contact_force"].values
    on_walls = ds["state_wall_force"].values
    present = ds["wall_present"].values.astype(bool)
    for w, label in enumerate(WALL_LABELS):
        rows = second == -1 - w
        if not present[w]:
            assert not rows.any(), label
        np.testing.assert_allclose(-f[rows].sum(axis=0), on_walls[w], rtol=1e-10, atol=1e-12,
                                   err_msg=label)
    # particles press down on the floor with their weight
    weight = ds["mass"].values.sum() * 9.81
    assert abs(on_walls[WALL_LABELS.index("z_min"), 2] + weight) < 0.05 * weight


def test_pair_rows_geometry(files):
    """Pair rows: first < second, and the contact point is R_first - h/2 from first's centre
    towards second."""
    ds = datasets.open_dataset(files[0]["settled"])
    s = datasets.state_from_dataset(ds)
    pos, r = s["position"], s["radius"]
    pair = s["contact_second"] >= 0
    a, b = s["contact_first"][pair], s["contact_second"][pair]
    assert len(a) > 0 and (a != b).all()
    d = pos[b] - pos[a]
    dist = np.linalg.norm(d, axis=1)
    h = r[a] + r[b] - dist
    assert (h > 0).all()
    expected = pos[a] + (r[a] - 0.5 * h)[:, None] * d / dist[:, None]
    np.testing.assert_allclose(s["contact_point"][pair], expected, rtol=0, atol=1e-12)
    # repulsion dominates: the normal part of the force on first points away from second
    normal = np.einsum("ci,ci->c", s["contact_force"][pair], d / dist[:, None])
    assert (normal < 0).mean() > 0.9
