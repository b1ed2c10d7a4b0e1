"""Tests for granular.io.paraview: a state written as VTK XML PolyData reads back with the same
points and arrays (force_sum checked against an independent sum over the contact rows), one
vertex cell per particle, binary appended compressed format, atomic writes, walls as quads."""

import os

import numpy as np
import pytest
import xarray as xr
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

from granular.analysis import stress
from granular.io import datasets, paraview
from granular.model.scene import WALL_LABELS, Scene
from granular.pipeline import simulation

import scenes

# A tiny frictional scene (12 spheres in 3 layers of 2 x 2 cells; the smoke scene of
# config/smoke.yaml on a smaller footprint, so that the spheres rest on each other): settles
# in about 2 s of simulated time, well under a second of wall time.
TINY = scenes.tiny()


@pytest.fixture(scope="module")
def settled(tmp_path_factory):
    """(path of settled.nc, its state dict) of the smoke scene: generate -> settle."""
    folder = tmp_path_factory.mktemp("vtp")
    scene = Scene.from_mapping(TINY)
    simulation.run_generate(scene, folder / "initial.nc")
    simulation.run_settle(scene, folder / "settled.nc", initial=folder / "initial.nc")
    path = folder / "settled.nc"
    return path, datasets.state_from_dataset(datasets.open_dataset(path))


def read_vtp(path):
    reader = vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    poly = reader.GetOutput()
    pd = poly.GetPointData()
    arrays = {pd.GetArrayName(k): vtk_to_numpy(pd.GetArray(k))
              for k in range(pd.GetNumberOfArrays())}
    return poly, arrays


def force_sum_by_rows(state):
    """Sum of |F| per particle over particle-particle contact rows, one row at a time."""
    out = np.zeros(len(state["position"]))
    for a, b, f in zip(state["contact_first"], state["contact_second"], state["contact_force"]):
        if b >= 0:
            m = float(np.sqrt(np.sum(np.asarray(f) ** 2)))
            out[a] += m
            out[b] += m
    return out


def test_round_trip_points_arrays_and_vertices(settled, tmp_path):
    _, state = settled
    n = len(state["position"])
    assert (state["contact_second"] >= 0).sum() > 0, "the test needs particle-particle contacts"
    out = tmp_path / "settled.vtp"
    assert paraview.write_vtp(state, out) == str(out)
    poly, arrays = read_vtp(out)
    assert poly.GetNumberOfPoints() == n
    np.testing.assert_array_equal(vtk_to_numpy(poly.GetPoints().GetData()), state["position"])
    np.testing.assert_array_equal(arrays["radius"], state["radius"])
    np.testing.assert_array_equal(arrays["velocity"], state["velocity"])
    np.testing.assert_array_equal(arrays["angular_velocity"], state["angular_velocity"])
    np.testing.assert_array_equal(arrays["mass"], state["mass"])
    assert set(arrays) == set(paraview.POINT_ARRAYS)          # every array documented
    np.testing.assert_array_equal(arrays["force_sum"], stress.particle_force_sum(state))
    np.testing.assert_allclose(arrays["force_sum"], force_sum_by_rows(state), rtol=1e-12)
    assert arrays["force_sum"].max() > 0
    assert arrays["velocity"].shape == arrays["angular_velocity"].shape == (n, 3)
    # one vertex cell per point, cell k holding point k; no other cells
    verts = poly.GetVerts()
    assert verts.GetNumberOfCells() == poly.GetNumberOfCells() == n
    np.testing.assert_array_equal(vtk_to_numpy(verts.GetConnectivityArray()), np.arange(n))
    np.testing.assert_array_equal(vtk_to_numpy(verts.GetOffsetsArray()), np.arange(n + 1))


def test_force_sum_of_a_hand_made_state(tmp_path):
    """Three spheres: pair contacts of |F| = 5 and 2 N, a wall contact that is not counted."""
    state = {
        "position": np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0]]),
        "velocity": np.array([[1.0, 2, 3], [0, 0, 0], [-1, 0, 0]]),
        "angular_velocity": np.array([[0.0, 0, 1], [0, 0, 0], [0, 2, 0]]),
        "radius": np.array([0.05, 0.05, 0.06]),
        "mass": np.array([1.0, 1.0, 1.5]),
        "contact_first": np.array([0, 1, 2]),
        "contact_second": np.array([1, 2, -5]),
        "contact_force": np.array([[3.0, 4, 0], [0, 0, 2], [0, 0, 10]]),
    }
    paraview.write_vtp(state, tmp_path / "three.vtp")
    poly, arrays = read_vtp(tmp_path / "three.vtp")
    np.testing.assert_allclose(arrays["force_sum"], [5.0, 7.0, 2.0])
    np.testing.assert_array_equal(arrays["velocity"], state["velocity"])
    assert poly.GetVerts().GetNumberOfCells() == 3


def test_binary_appended_compressed(settled, tmp_path):
    paraview.write_vtp(settled[1], tmp_path / "s.vtp")
    head = (tmp_path / "s.vtp").read_bytes()[:4000]
    assert b'compressor="vtkZLibDataCompressor"' in head
    assert b'format="appended"' in head and b'format="ascii"' not in head
    assert b'<AppendedData encoding="raw">' in (tmp_path / "s.vtp").read_bytes()


def test_atomic_write(settled, tmp_path, monkeypatch):
    state = settled[1]
    out = tmp_path / "out.vtp"
    paraview.write_vtp(state, out)
    assert sorted(os.listdir(tmp_path)) == ["out.vtp"]          # no temporary left over
    before = out.read_bytes()

    def failing_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(paraview.os, "replace", failing_replace)
    moved = dict(state, position=state["position"] + 1.0)
    with pytest.raises(OSError, match="disk full"):
        paraview.write_vtp(moved, out)
    assert out.read_bytes() == before                          # old file untouched
    assert sorted(os.listdir(tmp_path)) == ["out.vtp"]          # temporary removed
    monkeypatch.undo()
    bad = dict(state, radius=state["radius"][:-1])
    with pytest.raises(ValueError, match="radius"):
        paraview.write_vtp(bad, tmp_path / "bad.vtp")
    assert not (tmp_path / "bad.vtp").exists()


def test_walls_as_quads(settled, tmp_path):
    state = settled[1]
    paraview.write_walls_vtp(state, tmp_path / "walls.vtp")
    reader = vtkXMLPolyDataReader()
    reader.SetFileName(str(tmp_path / "walls.vtp"))
    reader.Update()
    poly = reader.GetOutput()
    assert poly.GetNumberOfPolys() == len(state["wall_labels"]) == 5     # no top wall yet
    index = vtk_to_numpy(poly.GetCellData().GetArray("wall_index"))
    assert [WALL_LABELS[k] for k in index] == list(state["wall_labels"])
    lower, upper = stress.box_bounds(state)
    b = poly.GetBounds()
    np.testing.assert_allclose([b[0], b[2], b[4]], lower)
    np.testing.assert_allclose([b[1], b[3], b[5]], upper)


def test_state_file_to_vtp(settled, tmp_path):
    path, state = settled
    n = paraview.state_file_to_vtp(path, tmp_path / "s.vtp", tmp_path / "w.vtp")
    assert n == len(state["position"])
    poly, arrays = read_vtp(tmp_path / "s.vtp")
    np.testing.assert_array_equal(vtk_to_numpy(poly.GetPoints().GetData()), state["position"])
    np.testing.assert_array_equal(arrays["force_sum"], stress.particle_force_sum(state))
    assert (tmp_path / "w.vtp").exists()
    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(foreign)
    with pytest.raises(datasets.DatasetError, match="not written by granular"):
        paraview.state_file_to_vtp(foreign, tmp_path / "f.vtp")
    assert not (tmp_path / "f.vtp").exists()
