"""netCDF datasets of the project (docs/datasets.md), with provenance, written
atomically.

Units: SI, stated per variable in ``units`` (UDUNITS strings); every variable's dims, units
and long name come from the one table :data:`granular.io.variables.VARIABLES`. Dimensions
``particle``, ``contact``, ``time``, ``wall``, ``i`` (and ``j``); the ``i``/``j`` coordinates
are "x","y","z", ``wall`` is labelled ``x_min x_max y_min y_max z_min z_max``. A contact row is
(first, second): ``contact_force`` is the force on ``first`` from ``second``, a wall is
``second = -1 - wall_index``. ``wall_force`` is the force the particles exert on each wall.

The datasets: a state (:func:`state_dataset`, read back by :func:`state_from_dataset`),
``settled.nc`` (:func:`settle_dataset`), ``compaction.nc`` (:func:`compaction_dataset`), a
trajectory (:func:`trajectory_dataset`), ``spheres.nc`` (:func:`spheres_dataset`),
``field.nc`` (:func:`field_dataset`), a packing's ``structure.nc``
(:func:`structure_dataset`), a sweep's ``summary.nc``
(:func:`sweep_summary_dataset`), ``paper_reference.nc`` (:func:`paper_reference_dataset`) and
the table's ``stress_ensemble.nc`` (:func:`ensemble_dataset`).

Every file carries the global attributes ``Conventions``, ``title``, ``granular_version``,
``dataset_id`` (hash of the stage's parameters, its parents' ids and the code version),
``parents``, ``parameters`` (JSON), ``created`` and ``history``. A file is written to a
temporary name in its folder and renamed, so a reader never sees it half-written
(:func:`atomic_path`, also used for the figures and the ParaView files).
"""

import contextlib
import hashlib
import json
import os
import tempfile
from datetime import datetime, timezone

import numpy as np
import xarray as xr

from .. import __version__
from ..analysis import stress, tables
from ..analysis.quantities import QUANTITIES
from ..analysis.tables import PAPER_VALUES
from ..model.scene import WALL_LABELS

# VARIABLES is imported for the readers of the contract: the table of every variable
from .variables import VARIABLES, variable, variables  # noqa: F401

AXES = ["x", "y", "z"]

STATE_VARIABLES = ("position", "velocity", "angular_velocity", "radius", "mass",
                   "contact_first", "contact_second", "contact_force", "contact_point",
                   "tangential_displacement")


class DatasetError(ValueError):
    """A netCDF file that is not a readable granular dataset of the expected kind."""


def _walls(state):
    present = np.zeros(len(WALL_LABELS), dtype=np.int8)
    position = np.full(len(WALL_LABELS), np.nan)
    velocity = np.zeros((len(WALL_LABELS), 3))
    for k, lb in enumerate(state["wall_labels"]):
        w = WALL_LABELS.index(lb)
        present[w] = 1
        position[w] = state["wall_position"][k]
        velocity[w] = state["wall_velocity"][k]
    return present, position, velocity


def state_dataset(state, time_name="state_time"):
    """An ``xarray.Dataset`` of one state dict
    (:meth:`granular.engine.engine.Engine.full_state`)."""
    present, position, velocity = _walls(state)
    data = {name: variable(name, state[name]) for name in STATE_VARIABLES}
    data["wall_present"] = variable("wall_present", present)
    data["wall_position"] = variable("wall_position", position)
    data["wall_velocity"] = variable("wall_velocity", velocity)
    if "wall_force" in state:
        data["state_wall_force"] = variable("state_wall_force", state["wall_force"])
    data[time_name] = variable("state_time", float(state["time"]))
    return xr.Dataset(data, coords={"i": AXES, "wall": list(WALL_LABELS)})


def state_from_dataset(ds):
    """The state dict (as :class:`granular.engine.engine.Engine` takes) stored in a dataset."""
    missing = [v for v in STATE_VARIABLES + ("wall_present", "wall_position") if v not in ds]
    if missing:
        raise DatasetError(f"{ds.encoding.get('source', 'dataset')}: not a granular state, "
                           f"missing variables {missing}")
    s = {name: ds[name].values for name in STATE_VARIABLES}
    present = ds["wall_present"].values.astype(bool)
    labels = [lb for lb, p in zip(WALL_LABELS, present) if p]
    s["wall_labels"] = labels
    s["wall_position"] = ds["wall_position"].values[present]
    s["wall_velocity"] = np.zeros((len(labels), 3))
    s["time"] = 0.0
    return s


def settle_dataset(result):
    """``settled.nc``: the settled state, the kinetic-energy histories (total and
    translational) and the snapshots."""
    ds = state_dataset(result.state)
    ds["kinetic_energy"] = variable("kinetic_energy", result.kinetic_energy)
    ds["translational_energy"] = variable("translational_energy", result.translational_energy)
    ds = ds.assign_coords(time=variable("time", result.time, dataset="settle"))
    req = sorted(result.snapshots)
    ds = ds.assign_coords(snapshot=variable("snapshot", np.array(req, dtype=float)))
    ds["snapshot_time"] = variable("snapshot_time",
                                   np.array([result.snapshots[t][0] for t in req], float))
    ds["snapshot_position"] = variable(
        "snapshot_position",
        np.array([result.snapshots[t][1] for t in req]).reshape(
            len(req), len(result.state["radius"]), 3))
    ds["dt"] = variable("dt", result.dt)
    return ds


def compaction_dataset(result):
    """``compaction.nc``: wall reactions, Eq. 1 and Eq. 2 stresses, strain and balance over
    time, and the final state."""
    ds = state_dataset(result.state)
    ds = ds.assign_coords(time=variable("time", result.time, dataset="compaction"), j=AXES)
    present = ds["wall_present"].values.astype(bool)
    top = result.wall_position[:, WALL_LABELS.index("z_max")]
    floor = result.box_lower[:, 2]
    weight = result.weight
    error, lateral = stress.vertical_balance(result.wall_force, weight)
    ds.update(variables("compaction", {
        "wall_force": result.wall_force,
        "wall_position_t": result.wall_position,
        "top_wall_z": top,
        "vertical_strain": (top - top[0]) / (top[0] - floor[0]),
        "stress_eq1": result.stress_eq1,
        "stress_eq2": stress.eq2(result.wall_force, result.box_lower, result.box_upper, present),
        "equilibrium_error": error,
        "lateral_weight_fraction": lateral,
        "box_volume": np.prod(result.box_upper - result.box_lower, axis=1),
        "kinetic_energy": result.kinetic_energy,
        "weight": weight,
        "dt": result.dt,
    }))
    return ds


def trajectory_dataset(frames):
    """A trajectory: positions, velocities, angular velocities and the summed contact force on
    each particle at every frame, plus every frame's contacts in one ``contact`` list tagged
    with ``contact_frame``."""
    t = np.array([f["time"] for f in frames])
    stack = lambda k: np.array([f[k] for f in frames])   # noqa: E731
    net = []
    for f in frames:
        fs = np.zeros_like(f["position"])
        np.add.at(fs, f["contact_first"], f["contact_force"])
        pair = f["contact_second"] >= 0
        np.add.at(fs, f["contact_second"][pair], -f["contact_force"][pair])
        net.append(fs)
    cat = lambda k: np.concatenate([f[k] for f in frames])   # noqa: E731
    frame = np.concatenate([np.full(len(f["contact_first"]), k) for k, f in enumerate(frames)])
    frames_of = ("time", "particle", "i")
    data = {name: variable(name, stack(name), dims=frames_of)
            for name in ("position", "velocity", "angular_velocity")}
    data.update(variables("trajectory", {
        "contact_force_sum": np.array(net), "wall_force": stack("wall_force"),
        "radius": frames[0]["radius"], "mass": frames[0]["mass"], "contact_frame": frame,
        "contact_first": cat("contact_first"), "contact_second": cat("contact_second"),
        **{name: cat(name).reshape(-1, 3)
           for name in ("contact_force", "contact_point", "tangential_displacement")}}))
    return xr.Dataset(data, coords={"time": variable("time", t, dataset="trajectory"),
                                    "i": AXES, "wall": list(WALL_LABELS)})


def dataset_id(stage, parameters, parents, code=None):
    """Hash (16 hex digits) of what made a dataset: its stage, the stage's parameters, its
    parents' ids, the package version and the fingerprint of the stage's code
    (``code``, a :class:`granular.io.provenance.Code`; None for a file no stage made)."""
    blob = json.dumps({"stage": stage, "parameters": parameters, "parents": list(parents),
                       "version": __version__,
                       "code": code.fingerprint if code is not None else None},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


@contextlib.contextmanager
def atomic_path(path):
    """A temporary path in ``path``'s folder that replaces ``path`` when the block succeeds
    and is removed when it fails: a reader sees the old file or the whole new one."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp", dir=folder)
    os.close(fd)
    os.chmod(tmp, 0o644)   # mkstemp makes 0600; outputs are meant to be shared
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def write_text(path, text):
    """Write the text file ``path`` (UTF-8) atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)


def write(ds, path, stage, parameters, parents=(), title=None, code=None):
    """Write ``ds`` to ``path`` atomically with the contract's global attributes.

    ``parents`` are the ids of the datasets this one was made from; ``code`` the
    :class:`granular.io.provenance.Code` of the stage that made it, recorded as
    ``granular_code``, ``granular_code_of`` and (in a git checkout) ``granular_commit``.
    Returns the dataset id.
    """
    path = os.fspath(path)
    did = dataset_id(stage, parameters, parents, code)
    now = datetime.now(timezone.utc).isoformat(timespec="seconds")
    ds = ds.copy()
    ds.attrs.update({
        "Conventions": "CF-1.10",
        "title": title or f"granular {stage} dataset",
        "source": f"granular {__version__}",
        "references": "Balevicius R., Markauskas D. (2007) Numerical stress analysis of "
                      "granular material. Mechanika 4(66)",
        "granular_version": __version__,
        "granular_stage": stage,
        "dataset_id": did,
        "parents": " ".join(parents),
        "parameters": json.dumps(parameters, sort_keys=True, default=str),
        "created": now,
        "history": f"{now} granular {__version__}: {stage}",
    })
    if code is not None:
        ds.attrs.update(granular_code=code.fingerprint, granular_code_of=code.key)
        if code.commit:
            ds.attrs["granular_commit"] = code.commit
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")
    return did


def concat(loaded, dim):
    """The datasets ``loaded`` (as :func:`open_dataset` reads them) joined along ``dim``, each
    variable's file encoding dropped: a string width or a dtype read from one file must not
    truncate or cast another file's values when the join is written."""
    joined = xr.concat(loaded, dim=dim)
    for v in joined.variables.values():
        v.encoding = {}
    return joined


def open_dataset(path, stage=None):
    """Open a granular dataset, loaded into memory; a truncated, foreign or wrong-stage file
    raises :class:`DatasetError` naming the file and what is wrong."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise DatasetError(f"{path}: no such file")
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            ds = ds.load()
    except Exception as exc:   # netCDF4/HDF5 raise several types for damaged files
        raise DatasetError(f"{path}: not a readable netCDF file (truncated or damaged?): "
                           f"{exc}") from None
    if "granular_version" not in ds.attrs:
        raise DatasetError(f"{path}: a netCDF file, but not written by granular "
                           f"(no 'granular_version' attribute)")
    if stage is not None and ds.attrs.get("granular_stage") not in (
            (stage,) if isinstance(stage, str) else tuple(stage)):
        raise DatasetError(f"{path}: a granular '{ds.attrs.get('granular_stage')}' dataset, "
                           f"expected {stage!r}")
    ds.encoding["source"] = path
    return ds


def open_state(path, stage):
    """``(state, dataset_id)`` of the state file ``path`` of ``stage`` (a name or several, as
    :func:`open_dataset`): the state dict of :func:`state_from_dataset` and the file's id, the
    parent id of what is made from it."""
    ds = open_dataset(path, stage)
    return state_from_dataset(ds), ds.attrs["dataset_id"]


def restart_bytes(path):
    """The LAMMPS restart file a lammps settle stored in state file ``path``
    (``lammps_restart``), as bytes; None when another engine made it."""
    with xr.open_dataset(path, engine="netcdf4") as ds:
        if "lammps_restart" not in ds:
            return None
        return ds["lammps_restart"].values.astype(np.uint8).tobytes()


def spheres_dataset(axes, index, centres, radius, measured, lower, upper):
    """``spheres.nc``: the representative spheres of :func:`granular.analysis.spheres.lattice`
    (``axes`` the lattice's x, y, z coordinates, ``index`` each sphere's lattice index,
    ``centres`` (m), ``radius`` (m), ``measured`` its volumes, porosity, counts and stress,
    ``lower``/``upper`` the box, m)."""
    data = variables("spheres", {
        "center": centres, "sphere_radius": np.full(len(centres), radius),
        **{k: measured[k] for k in ("volume", "solid_volume", "porosity", "n_particles",
                                    "stress")},
        "lattice_index": index, "box_lower": lower, "box_upper": upper,
        "lattice_x": axes[0], "lattice_y": axes[1], "lattice_z": axes[2]})
    return xr.Dataset(data, coords={"i": AXES, "j": AXES, "axis": AXES})


STRUCTURE_SCALARS = ("q6_global", "q6_interior", "q6_mean", "crystal_fraction",
                     "crystal_fraction_interior", "z_pairs", "z_walls", "z_mechanical",
                     "rattler_fraction", "neighbours_mean")
"""The scalars (1) of a packing's structure (:func:`granular.analysis.structure.measure`)."""

STRUCTURE_WALLS = ("first_peak", "second_peak", "layering", "coverage")
"""The layering scalars (1) of each lateral wall."""


def structure_dataset(measured):
    """``structure.nc``: the structure of one packing, ``measured`` by
    :func:`granular.analysis.structure.measure` (per particle: q6, neighbour and crystal-bond
    counts, crystal-like and interior flags, contacts; the global scalars; the lateral walls'
    density profiles and layering scalars), with its ``settings`` (neighbour rule, cutoff in
    m, thresholds) as global attributes ``structure_<setting>``."""
    data = variables("structure", {
        **{k: measured[k] for k in ("q6", "neighbour_count", "crystal_bonds",
                                    "pair_contacts", "wall_contacts")},
        **{k: measured[k].astype(np.int8) for k in ("crystal_like", "interior")},
        **{k: measured[k] for k in STRUCTURE_SCALARS},
        "neighbour_cutoff": measured["cutoff"], "mean_diameter": measured["mean_diameter"],
        "density_profile": measured["profile"],
        **{k: measured[k] for k in STRUCTURE_WALLS}})
    coords = variables("structure", {
        "lateral_wall": np.array(measured["walls_measured"], dtype=object),
        "wall_distance": measured["wall_distance"]})
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update({f"structure_{k}": v for k, v in measured["settings"].items()})
    return ds


def field_dataset(field):
    """``field.nc``: the stress field of :func:`granular.analysis.field.stress_field` (a dict
    of the grid ``x``, ``y``, ``z`` (m), ``stress`` (Pa), ``principal_stress`` (Pa) and
    ``principal_direction`` (1)).

    Variables ``stress(x,y,z,i,j)``, ``principal_stress(x,y,z,principal)`` and
    ``principal_direction(x,y,z,i,principal)``; coordinates ``x, y, z``, ``i, j`` =
    "x","y","z" and ``principal`` = 1, 2, 3 (most to least compressive). No global attributes.
    """
    coords = variables("field", {a: field[a] for a in AXES})
    coords.update(variables("field", {"i": AXES, "j": AXES, "principal": np.array([1, 2, 3])}))
    return xr.Dataset(variables("field", {k: field[k] for k in
                                          ("stress", "principal_stress", "principal_direction")}),
                      coords=coords)


def sweep_summary_dataset(summary, friction, count, seed):
    """A sweep's ``summary.nc`` over the dimension ``case``: the per-case numbers of
    :func:`granular.analysis.sweeps.summarise` (stresses in Pa, ratios 1) with the cases'
    coordinates ``friction``, ``count`` and ``seed``."""
    return xr.Dataset(variables("sweep", summary),
                      coords={**variables("sweep", {"friction": friction, "count": count,
                                                    "seed": seed}),
                              "i": AXES, "j": AXES})


def ensemble_dataset(members, reference):
    """``tables/stress_ensemble.nc``: the table's quantities
    (:data:`granular.analysis.tables.QUANTITIES`, SI units) of every member of each scene's
    ensemble, over the dimensions ``scene`` and ``seed`` (NaN where a scene has fewer
    seeds), and the paper's values ``paper_<quantity>(scene)`` (NaN where it gives none).
    ``members`` maps a scene name to ``(reference case or None, {seed: quantities})`` with
    the quantities of :func:`granular.analysis.tables.quantities`; ``reference`` is
    ``paper_reference.nc``."""
    scenes = list(members)
    seeds = sorted({s for _, by_seed in members.values() for s in by_seed})
    data = {}
    for q in QUANTITIES:
        grid = np.full((len(scenes), len(seeds)), np.nan)
        for a, name in enumerate(scenes):
            for seed, values in members[name][1].items():
                grid[a, seeds.index(seed)] = values[q.name]
        data[q.name] = grid
        data[f"paper_{q.name}"] = [tables.paper_value(reference, members[n][0], q.name)
                                   for n in scenes]
    data["reference"] = np.array([members[n][0] or "" for n in scenes], dtype=object)
    data["members"] = np.array([len(members[n][1]) for n in scenes])
    return xr.Dataset(variables("ensemble", data),
                      coords=variables("ensemble", {"scene": np.array(scenes, dtype=object),
                                                    "seed": np.array(seeds)}))


def paper_reference_dataset(values):
    """``paper_reference.nc``: the paper's reported values (a mapping as in
    ``workflow/data/paper_values.yaml``) over the dimension ``case``: the Eq. 1 tensor at
    t = 1 s (Pa), the friction coefficient and
    :data:`granular.analysis.tables.PAPER_VALUES` (1)."""
    names = list(values["cases"])
    get = lambda k: np.array([float(values["cases"][n][k]) for n in names])   # noqa: E731
    ds = xr.Dataset(
        variables("paper", {"stress_eq1": np.array([values["cases"][n]["stress_eq1"]
                                                    for n in names], float),
                            "friction": get("friction")}),
        coords={"case": names, "i": AXES, "j": AXES})
    ds.update(variables("paper", {key: get(key) for key in PAPER_VALUES}))
    ds.attrs["source"] = values["source"]
    return ds
