"""netCDF datasets of the project (DESIGN.md, "Dataset contract"), with provenance, written
atomically.

Units: SI, stated per variable in ``units`` (UDUNITS strings). Dimensions ``particle``,
``contact``, ``time``, ``wall``, ``i`` (and ``j``); the ``i``/``j`` coordinates are "x","y","z",
``wall`` is labelled ``x_min x_max y_min y_max z_min z_max``. A contact row is
(first, second): ``contact_force`` is the force on ``first`` from ``second``, a wall is
``second = -1 - wall_index``. ``wall_force`` is the force the particles exert on each wall.

Every file carries the global attributes ``Conventions``, ``title``, ``granular_version``,
``dataset_id`` (hash of the stage's parameters, its parents' ids and the code version),
``parents``, ``parameters`` (JSON), ``created`` and ``history``. A file is written to a
temporary name in its folder and renamed, so a reader never sees it half-written.
"""

import contextlib
import hashlib
import json
import os
import tempfile
from datetime import datetime, timezone

import numpy as np
import xarray as xr

from . import __version__
from .scene import WALL_LABELS

AXES = ["x", "y", "z"]

# name -> (dims, units, long_name)
VARIABLES = {
    "position": (("particle", "i"), "m", "particle centre"),
    "velocity": (("particle", "i"), "m s-1", "particle velocity"),
    "angular_velocity": (("particle", "i"), "rad s-1", "particle angular velocity"),
    "radius": (("particle",), "m", "particle radius"),
    "mass": (("particle",), "kg", "particle mass"),
    "contact_first": (("contact",), "1", "first particle of the contact"),
    "contact_second": (("contact",), "1", "second particle, or -1-wall_index for a wall"),
    "contact_force": (("contact", "i"), "N", "contact force on first from second"),
    "contact_point": (("contact", "i"), "m", "contact point"),
    "tangential_displacement": (("contact", "i"), "m",
                                "integrated tangential displacement xi of the contact"),
    "wall_present": (("wall",), "1", "1 where the run has this wall"),
    "wall_position": (("wall",), "m", "wall plane coordinate along its axis"),
    "wall_velocity": (("wall", "i"), "m s-1", "wall velocity"),
    "state_wall_force": (("wall", "i"), "N", "force of the particles on each wall in this state"),
}

STATE_VARIABLES = ("position", "velocity", "angular_velocity", "radius", "mass",
                   "contact_first", "contact_second", "contact_force", "contact_point",
                   "tangential_displacement")


class DatasetError(ValueError):
    """A netCDF file that is not a readable granular dataset of the expected kind."""


def _var(name, data, dims=None, units=None, long_name=None):
    d, u, ln = VARIABLES.get(name, (dims, units, long_name))
    return xr.Variable(dims or d, np.asarray(data), {"units": units or u,
                                                     "long_name": long_name or ln})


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
    """An ``xarray.Dataset`` of one state dict (:meth:`granular.simulate.Engine.full_state`)."""
    present, position, velocity = _walls(state)
    data = {name: _var(name, state[name]) for name in STATE_VARIABLES}
    data["wall_present"] = _var("wall_present", present)
    data["wall_position"] = _var("wall_position", position)
    data["wall_velocity"] = _var("wall_velocity", velocity)
    if "wall_force" in state:
        data["state_wall_force"] = _var("state_wall_force", state["wall_force"])
    data[time_name] = xr.Variable((), float(state["time"]),
                                  {"units": "s", "long_name": "stage time of this state"})
    return xr.Dataset(data, coords={"i": AXES, "wall": list(WALL_LABELS)})


def state_from_dataset(ds):
    """The state dict (as :class:`granular.simulate.Engine` takes) stored in a dataset."""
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
    """``settled.nc``: the settled state, the kinetic-energy history and the snapshots."""
    ds = state_dataset(result.state)
    ds["kinetic_energy"] = xr.Variable(("time",), result.kinetic_energy,
                                       {"units": "J", "long_name": "kinetic energy"})
    ds = ds.assign_coords(time=xr.Variable(("time",), result.time,
                                           {"units": "s", "long_name": "settling time"}))
    req = sorted(result.snapshots)
    ds = ds.assign_coords(snapshot=xr.Variable(("snapshot",), np.array(req, dtype=float),
                                               {"units": "s", "long_name": "requested time"}))
    ds["snapshot_time"] = xr.Variable(("snapshot",),
                                      np.array([result.snapshots[t][0] for t in req], float),
                                      {"units": "s", "long_name": "time of the snapshot"})
    ds["snapshot_position"] = xr.Variable(
        ("snapshot", "particle", "i"),
        np.array([result.snapshots[t][1] for t in req]).reshape(
            len(req), len(result.state["radius"]), 3),
        {"units": "m", "long_name": "particle centre at the snapshot"})
    ds["dt"] = xr.Variable((), result.dt, {"units": "s", "long_name": "time step"})
    return ds


def compaction_dataset(result):
    """``compaction.nc``: wall reactions, Eq. 1 and Eq. 2 stresses, strain and balance over
    time, and the final state."""
    from . import stress
    ds = state_dataset(result.state)
    t = ("time",)
    ds = ds.assign_coords(time=xr.Variable(t, result.time,
                                           {"units": "s", "long_name": "compaction time"}),
                          j=AXES)
    present = ds["wall_present"].values.astype(bool)
    top = result.wall_position[:, WALL_LABELS.index("z_max")]
    floor = result.box_lower[:, 2]
    weight = result.weight
    error, lateral = stress.vertical_balance(result.wall_force, weight)
    eq2 = stress.eq2(result.wall_force, result.box_lower, result.box_upper, present)
    variables = {
        "wall_force": (("time", "wall", "i"), result.wall_force, "N",
                       "force of the particles on the wall"),
        "wall_position_t": (("time", "wall"), result.wall_position, "m",
                            "wall coordinate over time"),
        "top_wall_z": (t, top, "m", "top wall height"),
        "vertical_strain": (t, (top - top[0]) / (top[0] - floor[0]), "1",
                            "vertical strain: top wall travel over the initial packing height"),
        "stress_eq1": (("time", "i", "j"), result.stress_eq1, "Pa",
                       "stress tensor by volume averaging of contact forces (Eq. 1)"),
        "stress_eq2": (("time", "i"), eq2, "Pa", "normal stresses from mean wall reactions (Eq. 2)"),
        "equilibrium_error": (t, error, "1",
                              "vertical imbalance of all wall reactions and the weight, over the weight"),
        "lateral_weight_fraction": (t, lateral, "1",
                                    "fraction of the weight carried by the lateral walls"),
        "box_volume": (t, np.prod(result.box_upper - result.box_lower, axis=1), "m3",
                       "current box volume"),
        "kinetic_energy": (t, result.kinetic_energy, "J", "kinetic energy"),
    }
    for name, (dims, data, units, long_name) in variables.items():
        ds[name] = xr.Variable(dims, data, {"units": units, "long_name": long_name})
    ds["weight"] = xr.Variable((), weight, {"units": "N", "long_name": "weight of the particles"})
    ds["dt"] = xr.Variable((), result.dt, {"units": "s", "long_name": "time step"})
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
    ds = xr.Dataset(
        {"position": (("time", "particle", "i"), stack("position"), {"units": "m", "long_name": "particle centre"}),
         "velocity": (("time", "particle", "i"), stack("velocity"), {"units": "m s-1", "long_name": "particle velocity"}),
         "angular_velocity": (("time", "particle", "i"), stack("angular_velocity"),
                              {"units": "rad s-1", "long_name": "particle angular velocity"}),
         "contact_force_sum": (("time", "particle", "i"), np.array(net),
                               {"units": "N", "long_name": "sum of the contact forces on the particle"}),
         "wall_force": (("time", "wall", "i"), stack("wall_force"),
                        {"units": "N", "long_name": "force of the particles on the wall"}),
         "radius": _var("radius", frames[0]["radius"]), "mass": _var("mass", frames[0]["mass"]),
         "contact_frame": (("contact",), frame, {"units": "1", "long_name": "time index of the contact"}),
         "contact_first": _var("contact_first", cat("contact_first")),
         "contact_second": _var("contact_second", cat("contact_second")),
         "contact_force": _var("contact_force", cat("contact_force").reshape(-1, 3)),
         "contact_point": _var("contact_point", cat("contact_point").reshape(-1, 3)),
         "tangential_displacement": _var("tangential_displacement",
                                         cat("tangential_displacement").reshape(-1, 3))},
        coords={"time": ("time", t, {"units": "s", "long_name": "time"}), "i": AXES,
                "wall": list(WALL_LABELS)})
    return ds


def dataset_id(stage, parameters, parents):
    """Hash of a stage's parameters, its parents' ids and the code version (16 hex digits)."""
    blob = json.dumps({"stage": stage, "parameters": parameters, "parents": list(parents),
                       "version": __version__}, sort_keys=True, default=str)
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


def write(ds, path, stage, parameters, parents=(), title=None):
    """Write ``ds`` to ``path`` atomically with the contract's global attributes.

    ``parents`` are the ids of the datasets this one was made from. Returns the dataset id.
    """
    path = os.fspath(path)
    did = dataset_id(stage, parameters, parents)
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
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")
    return did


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


def spheres_dataset(axes, index, centres, radius, measured, lower, upper):
    """``spheres.nc``: the representative spheres of :func:`granular.spheres.lattice`."""
    s = ("sphere",)
    v = lambda dims, data, units, long_name: xr.Variable(dims, np.asarray(data),   # noqa: E731
                                                         {"units": units, "long_name": long_name})
    ds = xr.Dataset(
        {"center": v(("sphere", "i"), centres, "m", "centre of the representative sphere"),
         "sphere_radius": v(s, np.full(len(centres), radius), "m", "radius of the sphere"),
         "volume": v(s, measured["volume"], "m3", "sphere volume clipped by the walls"),
         "solid_volume": v(s, measured["solid_volume"], "m3",
                           "volume of material in the sphere, overlaps excluded"),
         "porosity": v(s, measured["porosity"], "1", "porosity of the sphere"),
         "n_particles": v(s, measured["n_particles"], "1", "particles with centre in the sphere"),
         "stress": v(("sphere", "i", "j"), measured["stress"], "Pa",
                     "measurement-sphere stress tensor"),
         "lattice_index": v(("sphere", "axis"), index, "1", "index of the sphere on the lattice"),
         "box_lower": v(("i",), lower, "m", "lower box corner"),
         "box_upper": v(("i",), upper, "m", "upper box corner"),
         "lattice_x": v(("lattice_x",), axes[0], "m", "lattice x coordinates"),
         "lattice_y": v(("lattice_y",), axes[1], "m", "lattice y coordinates"),
         "lattice_z": v(("lattice_z",), axes[2], "m", "lattice z coordinates")},
        coords={"i": AXES, "j": AXES, "axis": AXES})
    return ds
