"""Particles (and box walls) of a state as VTK XML PolyData (``.vtp``) files, for ParaView.

``write_vtp(state, path)`` writes one point per particle at its centre, with one vertex cell
per point (so ParaView draws them without further filters) and these point-data arrays, SI
units throughout:

==================== ======== ==========================================================
array                units    meaning
==================== ======== ==========================================================
``radius``           m        particle radius
``velocity``         m s-1    particle velocity (3 components)
``angular_velocity`` rad s-1  particle angular velocity (3 components)
``force_sum``        N        Σ_j |F_ij| over the particle's particle-particle contacts
                              (wall contacts not counted; the paper's Figs. 3 and 6;
                              :func:`granular.analysis.stress.particle_force_sum`)
``mass``             kg       particle mass
==================== ======== ==========================================================

(units and descriptions: :data:`POINT_ARRAYS`, from the table of :mod:`granular.io.variables`).
Coordinates are the particle centres in m (float64). The file is binary, appended and
zlib-compressed, and written atomically: to a temporary file in the same folder, then renamed
over ``path``, so ParaView never opens a half-written file. ``state_file_to_vtp(nc, vtp)``
converts a state file (``initial.nc``, ``settled.nc``, ``compaction.nc``: its final state);
``write_walls_vtp(state, path)`` writes the walls the state has as quads (cell data
``wall_index``, the index into ``x_min x_max y_min y_max z_min z_max``). The command line:
``granular vtp STATE.nc OUT.vtp [--walls WALLS.vtp]``.

Viewing in ParaView
-------------------
1. Open the ``.vtp`` and press Apply: the particles show as points.
2. Filters > Glyph. Glyph Type: **Sphere**; Orientation Array: No orientation array;
   Scale Array: **radius**; Scale Factor: **2**; Masking > Glyph Mode: **All Points**
   (the default, a uniform spatial distribution, draws only a sample of the particles).
   The factor is 2 because the glyph's scale is its *diameter*: the Sphere glyph source has
   radius 0.5, i.e. unit diameter, so a scale of 2·radius gives a sphere of the particle's
   radius. Raise the sphere's Theta/Phi Resolution for smoother spheres.
3. Colour the glyphs by **force_sum** (N) for the paper's Figs. 3/6, or by ``velocity``
   magnitude (m/s).
4. Optionally open the walls file and set its Opacity to about 0.2 (or Representation:
   Wireframe) to see the box.

A lighter alternative for large assemblies (no filter): Representation **Point Gaussian**,
Shader Preset "Sphere", Scale By Array ticked with ``radius``, Use Scale Function unticked and
Gaussian Radius 1 (its scale is a radius, not a diameter, hence 1 here and not 2).
"""

import os

import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk
from vtkmodules.vtkCommonCore import vtkPoints
from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

from ..analysis import stress
from ..model.scene import WALL_LABELS
from . import datasets
from .variables import VARIABLES

#: point-data array -> (units, description); the arrays :func:`write_vtp` writes
POINT_ARRAYS = {name: (VARIABLES[name].units, VARIABLES[name].long_name)
                for name in ("radius", "velocity", "angular_velocity", "force_sum", "mass")}


def _array(name, values):
    arr = numpy_to_vtk(np.ascontiguousarray(values), deep=True)
    arr.SetName(name)
    return arr


def _write_atomic(polydata, path):
    """Write ``polydata`` to ``path`` (binary, appended, zlib) through a temporary file in the
    same folder that is renamed over ``path``; nothing is left behind on failure."""
    path = os.fspath(path)
    writer = vtkXMLPolyDataWriter()
    writer.SetInputData(polydata)
    writer.SetDataModeToAppended()
    writer.EncodeAppendedDataOff()          # raw binary, not base64
    writer.SetCompressorTypeToZLib()
    writer.SetHeaderTypeToUInt64()          # no 4 GiB limit on a block
    with datasets.atomic_path(path) as tmp:
        writer.SetFileName(tmp)
        if writer.Write() != 1 or writer.GetErrorCode() != 0:
            raise OSError(f"{path}: VTK could not write the file (error code "
                          f"{writer.GetErrorCode()})")
    return path


def particles_polydata(state):
    """A ``vtkPolyData`` of the particles of ``state``: points at the centres, one vertex cell
    per point, point data as listed in :data:`POINT_ARRAYS`."""
    pos = np.asarray(state["position"], dtype=np.float64).reshape(-1, 3)
    n = len(pos)
    data = {
        "radius": np.asarray(state["radius"], dtype=np.float64),
        "velocity": np.asarray(state["velocity"], dtype=np.float64),
        "angular_velocity": np.asarray(state["angular_velocity"], dtype=np.float64),
        "force_sum": stress.particle_force_sum(state),
        "mass": np.asarray(state["mass"], dtype=np.float64),
    }
    for name, values in data.items():
        want = (n, 3) if name in ("velocity", "angular_velocity") else (n,)
        if values.shape != want:
            raise ValueError(f"state array {name!r} has shape {values.shape}, expected {want}")
    points = vtkPoints()
    points.SetData(_array("position", pos))
    verts = vtkCellArray()
    # one vertex cell per point: offsets 0..n, connectivity 0..n-1
    verts.SetData(_array("offsets", np.arange(n + 1, dtype=np.int64)),
                  _array("connectivity", np.arange(n, dtype=np.int64)))
    poly = vtkPolyData()
    poly.SetPoints(points)
    poly.SetVerts(verts)
    pd = poly.GetPointData()
    for name, values in data.items():
        pd.AddArray(_array(name, values))
    pd.SetActiveScalars("force_sum")
    return poly


def write_vtp(state, path):
    """Write the particles of a state dict to ``path`` (``.vtp``) atomically; returns the path.

    ``state`` needs ``position``, ``velocity``, ``angular_velocity``, ``radius``, ``mass`` and
    the contact rows ``contact_first``, ``contact_second``, ``contact_force`` (for
    ``force_sum``), as :func:`granular.io.datasets.state_from_dataset` gives them."""
    return _write_atomic(particles_polydata(state), path)


def walls_polydata(state):
    """A ``vtkPolyData`` with one quad per wall the state has, spanning the box of
    :func:`granular.analysis.stress.box_bounds`; cell data ``wall_index`` (into WALL_LABELS)."""
    lower, upper = stress.box_bounds(state)
    corners, index = [], []
    for label in state["wall_labels"]:
        a = "xyz".index(label[0])
        b, c = [k for k in range(3) if k != a]
        x = lower[a] if label.endswith("min") else upper[a]
        for ub, uc in ((0, 0), (1, 0), (1, 1), (0, 1)):
            p = np.empty(3)
            p[a] = x
            p[b] = upper[b] if ub else lower[b]
            p[c] = upper[c] if uc else lower[c]
            corners.append(p)
        index.append(WALL_LABELS.index(label))
    nq = len(index)
    points = vtkPoints()
    points.SetData(_array("position", np.array(corners, dtype=np.float64).reshape(-1, 3)))
    quads = vtkCellArray()
    quads.SetData(_array("offsets", 4 * np.arange(nq + 1, dtype=np.int64)),
                  _array("connectivity", np.arange(4 * nq, dtype=np.int64)))
    poly = vtkPolyData()
    poly.SetPoints(points)
    poly.SetPolys(quads)
    poly.GetCellData().AddArray(_array("wall_index", np.array(index, dtype=np.int32)))
    return poly


def write_walls_vtp(state, path):
    """Write the walls of a state as quads to ``path`` (``.vtp``) atomically; returns the path."""
    return _write_atomic(walls_polydata(state), path)


def state_file_to_vtp(nc_path, vtp_path, walls_path=None):
    """Convert the (final) state of a granular state file to ``vtp_path``, and its walls to
    ``walls_path`` when given. Returns the number of particles written. A file that is not a
    granular state raises :class:`granular.io.datasets.DatasetError`."""
    state = datasets.state_from_dataset(datasets.open_dataset(nc_path))
    write_vtp(state, vtp_path)
    if walls_path is not None:
        write_walls_vtp(state, walls_path)
    return len(state["position"])
