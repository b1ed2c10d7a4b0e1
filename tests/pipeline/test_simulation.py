"""Tests for granular.pipeline.simulation's file-to-file stages: a settle that generates its
particles (as the workflow's settle jobs do) writes the state a settle from the generated
``initial.nc`` writes, bit for bit."""

import pytest
import xarray as xr

from granular.io.datasets import DatasetError
from granular.model.scene import Scene
from granular.pipeline import simulation

import scenes


@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_a_settle_that_generates_its_particles_is_the_settle_from_initial_nc(tmp_path, friction):
    scene = Scene.from_mapping(scenes.tiny("sceneA", friction=friction))
    simulation.run_generate(scene, tmp_path / "initial.nc")
    simulation.run_settle(scene, tmp_path / "from_initial.nc", initial=tmp_path / "initial.nc")
    simulation.run_settle(scene, tmp_path / "generated.nc")
    with xr.open_dataset(tmp_path / "from_initial.nc") as a, \
            xr.open_dataset(tmp_path / "generated.nc") as b:
        assert a["time"].size > 10 and a.sizes["contact"] > 0
        assert set(a.data_vars) == set(b.data_vars)
        xr.testing.assert_equal(a, b)              # every value, exactly
        assert a.attrs["parents"] and not b.attrs["parents"]


def test_a_settle_continues_from_the_end_its_parent_kept_and_equals_one_from_the_start(
        tmp_path, caplog):
    """`keep` leaves the settling's end beside its file; a settle of a later rule continues
    from it (its parent that file), and without it settles from the start: the same data
    bit for bit, and the same dataset id."""
    early = Scene.from_mapping({**scenes.tiny("early"), "settle": {
        **scenes.tiny()["settle"], "kinetic_energy_threshold": 1e-3, "energy": "translational"}})
    late = Scene.from_mapping(scenes.tiny("late"))
    assert late.settle.stops_after(early.settle)
    pid = simulation.run_settle(early, tmp_path / "early.nc", keep=True)
    kept = simulation.resume_path(tmp_path / "early.nc")
    assert kept.endswith("early.nc.resume.npz")
    with caplog.at_level("INFO", logger="granular"):
        a = simulation.run_settle(late, tmp_path / "continued.nc", continues=tmp_path / "early.nc")
    assert "continuing the settling of" in caplog.text
    (tmp_path / "early.nc.resume.npz").unlink()
    caplog.clear()
    with caplog.at_level("INFO", logger="granular"):
        b = simulation.run_settle(late, tmp_path / "again.nc", continues=tmp_path / "early.nc")
    assert "continuing" not in caplog.text
    assert a == b
    with xr.open_dataset(tmp_path / "continued.nc") as x, \
            xr.open_dataset(tmp_path / "again.nc") as y, \
            xr.open_dataset(tmp_path / "early.nc") as e:
        xr.testing.assert_equal(x, y)
        assert x.attrs["parents"] == pid
        assert x["time"].values[-1] > e["time"].values[-1]


def test_a_settle_refuses_to_continue_a_settling_of_another_trajectory_or_a_later_stop(
        tmp_path):
    """Another seed is another trajectory, and a rule that stops earlier cannot continue a
    later one: both refused, naming the file, before anything runs."""
    late = Scene.from_mapping(scenes.tiny("late"))
    simulation.run_settle(late, tmp_path / "late.nc", keep=True)
    other_seed = Scene.from_mapping({**scenes.tiny("seed"), "particles": {
        **scenes.tiny()["particles"], "seed": 7}})
    early = Scene.from_mapping({**scenes.tiny("early"), "settle": {
        **scenes.tiny()["settle"], "kinetic_energy_threshold": 1e-3, "energy": "translational"}})
    for scene in (other_seed, early):
        with pytest.raises(DatasetError, match="late.nc: not a settling that"):
            simulation.run_settle(scene, tmp_path / "out.nc", continues=tmp_path / "late.nc")
        assert not (tmp_path / "out.nc").exists()
