"""Checkpoints: a killed or interrupted stage resumes and ends bit for bit like an
uninterrupted one."""

import os
import signal
import subprocess
import sys
import time

import pytest
import xarray as xr
import yaml

from granular.model.scene import Scene
from granular.pipeline import checkpoint, simulation

import scenes


def _scene(friction, interval=0.2, **settle):
    m = scenes.tiny(friction=friction, snapshot_times=(0.5,))
    m["settle"].update({"kinetic_energy_threshold": 1e-6, "max_time": 10.0, **settle})
    m["compact"] = {"duration": 0.6, "sample_interval": 0.01}
    m["checkpoint"] = {"interval": interval}
    return Scene.from_mapping(m)


def _same_data(a, b):
    with xr.open_dataset(a) as x, xr.open_dataset(b) as y:
        xr.testing.assert_equal(x, y)          # values, dims, coords, variable attributes
        assert x.attrs["dataset_id"] == y.attrs["dataset_id"]


class _Interrupt(Exception):
    pass


def _interrupt_after_saves(monkeypatch, n):
    """Make the n-th checkpoint save interrupt the run right after writing (like Ctrl-C)."""
    real = checkpoint.Checkpoint.save
    count = {"saves": 0}

    def save(self, snapshot, stage, time):
        real(self, snapshot, stage, time)
        count["saves"] += 1
        if count["saves"] == n:
            raise _Interrupt
    monkeypatch.setattr(checkpoint.Checkpoint, "save", save)
    return count


@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_interrupted_settle_resumes_bit_for_bit(tmp_path, monkeypatch, friction):
    """Settling interrupted after its second checkpoint and rerun ends with the same data
    as an uninterrupted run; the checkpoint is gone afterwards."""
    sc = _scene(friction)
    simulation.run_settle(sc, tmp_path / "whole.nc")
    _interrupt_after_saves(monkeypatch, 2)
    with pytest.raises(_Interrupt):
        simulation.run_settle(sc, tmp_path / "resumed.nc")
    ckpt = tmp_path / "resumed.nc.checkpoint.npz"
    assert ckpt.exists() and not (tmp_path / "resumed.nc").exists()
    monkeypatch.undo()
    simulation.run_settle(sc, tmp_path / "resumed.nc")
    _same_data(tmp_path / "whole.nc", tmp_path / "resumed.nc")
    assert not ckpt.exists()


def test_interrupted_compaction_resumes_bit_for_bit(tmp_path, monkeypatch):
    """The same for the compaction stage, wall motion and sampled series included."""
    sc = _scene(0.3)
    simulation.run_settle(sc, tmp_path / "settled.nc")
    simulation.run_compact(sc, tmp_path / "settled.nc", tmp_path / "whole.nc")
    _interrupt_after_saves(monkeypatch, 1)
    with pytest.raises(_Interrupt):
        simulation.run_compact(sc, tmp_path / "settled.nc", tmp_path / "resumed.nc")
    monkeypatch.undo()
    simulation.run_compact(sc, tmp_path / "settled.nc", tmp_path / "resumed.nc")
    _same_data(tmp_path / "whole.nc", tmp_path / "resumed.nc")


def test_checkpoint_of_other_parameters_is_ignored(tmp_path, monkeypatch):
    """A checkpoint left by a run with other parameters is not resumed from."""
    sc = _scene(0.3)
    _interrupt_after_saves(monkeypatch, 1)
    with pytest.raises(_Interrupt):
        simulation.run_settle(sc, tmp_path / "out.nc")
    monkeypatch.undo()
    other = sc.updated({"contact": {"friction": 0.2}})
    simulation.run_settle(other, tmp_path / "out.nc")
    simulation.run_settle(other, tmp_path / "fresh.nc")
    _same_data(tmp_path / "out.nc", tmp_path / "fresh.nc")


def test_sigkill_during_settle_then_rerun_is_identical(tmp_path):
    """SIGKILL a settle run part way (after a checkpoint), rerun the same command: the output
    equals an uninterrupted run's."""
    m = Scene.from_mapping({"particles": {"count": 336}, "contact": {"friction": 0.3},
                            "settle": {"max_time": 15.0, "snapshot_times": [0.5]},
                            "checkpoint": {"interval": 0.25}}).to_mapping()
    scene_file = tmp_path / "scene.yaml"
    scene_file.write_text(yaml.safe_dump(m))
    cmd = [sys.executable, "-m", "granular.cli", "run", str(scene_file), "--stage", "settle",
           "--quiet"]
    out = tmp_path / "settled.nc"
    ckpt = tmp_path / "settled.nc.checkpoint.npz"
    proc = subprocess.Popen(cmd + ["--out", str(out)])
    deadline = time.time() + 120
    while not ckpt.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.005)
    first = ckpt.stat().st_mtime_ns if ckpt.exists() else None
    while (ckpt.exists() and ckpt.stat().st_mtime_ns == first and proc.poll() is None
           and time.time() < deadline):
        time.sleep(0.005)                 # kill just after the second checkpoint
    assert proc.poll() is None, "the run ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert ckpt.exists() and not out.exists()
    rerun = subprocess.run(cmd + ["--out", str(out)], capture_output=True, text=True)
    assert rerun.returncode == 0, rerun.stderr
    subprocess.run(cmd + ["--out", str(tmp_path / "whole.nc")], check=True)
    _same_data(out, tmp_path / "whole.nc")
    assert not ckpt.exists()
