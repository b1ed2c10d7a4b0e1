"""Tests for granular.cli: ``granular run SCENE.yaml --stage ... --out ...`` end to end on a tiny
scene, exit codes (0 ok, 2 bad scene or input file, 1 failed run), messages that name the key
or file, progress logging, and the last good state of a failed settle."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from granular import cli
from granular.io import datasets

import scenes

# 12 particles, 3 layers of 2 x 2 cells: settles (frictionless) in about 2 s of simulated time.
# (The 0.3 x 0.2 m footprint of config/smoke.yaml puts all 12 on the floor, where frictionless
# spheres keep sliding, so it does not reach 1e-5 J within 5 s.)
TINY = scenes.tiny(friction=0.0)

GRANULAR = Path(sys.executable).parent / "granular"


pytestmark = pytest.mark.usefixtures("restore_logger")   # cli.main adds log handlers


def write_scene(path, **overrides):
    data = yaml.safe_load(yaml.safe_dump(TINY))
    for section, values in overrides.items():
        data.setdefault(section, {}).update(values)
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture
def scene_file(tmp_path):
    return write_scene(tmp_path / "tiny.yaml")


def run(*args):
    return cli.main(["run", *map(str, args)])


def test_pipeline_generate_settle_compact_trajectory(tmp_path, scene_file):
    """generate -> settle -> compact -> trajectory all exit 0 and write readable datasets."""
    initial, settled = tmp_path / "initial.nc", tmp_path / "settled.nc"
    compaction, traj = tmp_path / "compaction.nc", tmp_path / "trajectory.nc"
    assert run(scene_file, "--stage", "generate", "--out", initial) == 0
    assert run(scene_file, "--stage", "settle", "--from", initial, "--out", settled) == 0
    assert run(scene_file, "--stage", "compact", "--from", settled, "--out", compaction) == 0
    assert run(scene_file, "--stage", "trajectory", "--from", settled, "--out", traj,
               "--duration", "0.02", "--interval", "0.01") == 0
    ds_i = datasets.open_dataset(initial, "generate")
    ds_s = datasets.open_dataset(settled, "settle")
    ds_c = datasets.open_dataset(compaction, "compact")
    ds_t = datasets.open_dataset(traj)
    assert ds_i.sizes["particle"] == ds_s.sizes["particle"] == ds_c.sizes["particle"] == 12
    assert ds_s["kinetic_energy"].values[-1] < 1e-5
    assert ds_i.attrs["dataset_id"] in ds_s.attrs["parents"]
    assert ds_s.attrs["dataset_id"] in ds_c.attrs["parents"]
    assert ds_s.attrs["dataset_id"] in ds_t.attrs["parents"]
    assert ds_t.sizes["time"] == 3          # t = 0, 0.01, 0.02
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["tiny.yaml", "initial.nc", "settled.nc", "compaction.nc", "trajectory.nc"])


def test_settle_without_from_generates(tmp_path, scene_file):
    """settle with no --from generates the particles itself and has no parents."""
    out = tmp_path / "settled.nc"
    assert run(scene_file, "--stage", "settle", "--out", out) == 0
    ds = datasets.open_dataset(out, "settle")
    assert ds.attrs["parents"] == ""
    assert ds.sizes["particle"] == 12


def test_console_script(tmp_path, scene_file):
    """The installed `granular` script runs a stage (exit 0) and refuses a bad scene (exit 2)."""
    out = tmp_path / "initial.nc"
    ok = subprocess.run([str(GRANULAR), "run", str(scene_file), "--stage", "generate",
                         "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert datasets.open_dataset(out, "generate").sizes["particle"] == 12
    bad = write_scene(tmp_path / "bad.yaml", material={"poisson_ratio": 0.7})
    out_bad = tmp_path / "bad.nc"
    fail = subprocess.run([str(GRANULAR), "run", str(bad), "--stage", "generate",
                           "--out", str(out_bad)], capture_output=True, text=True, timeout=120)
    assert fail.returncode == 2
    assert "material.poisson_ratio" in fail.stderr
    assert "Traceback" not in fail.stderr
    assert not out_bad.exists()


@pytest.mark.parametrize("stage", ["generate", "settle"])
def test_bad_key_exits_2_naming_it(tmp_path, capsys, stage):
    """A scene with poisson_ratio 0.7 exits 2, names the key on stderr and in the log, writes
    nothing."""
    bad = write_scene(tmp_path / "bad.yaml", material={"poisson_ratio": 0.7})
    out, logfile = tmp_path / "out.nc", tmp_path / "run.log"
    assert run(bad, "--stage", stage, "--out", out, "--log", logfile) == 2
    assert "material.poisson_ratio" in capsys.readouterr().err
    assert "material.poisson_ratio" in logfile.read_text()
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml", "run.log"]


def test_unknown_key_exits_2_naming_it(tmp_path, capsys):
    """A misspelt key exits 2 with a message naming it."""
    bad = write_scene(tmp_path / "bad.yaml", material={"poison_ratio": 0.3})
    out = tmp_path / "out.nc"
    assert run(bad, "--stage", "generate", "--out", out) == 2
    assert "poison_ratio" in capsys.readouterr().err
    assert not out.exists()


def test_compact_without_from_exits_2(tmp_path, scene_file, capsys):
    """--stage compact with no --from exits 2 saying that it needs --from."""
    out = tmp_path / "compaction.nc"
    assert run(scene_file, "--stage", "compact", "--out", out) == 2
    assert "--from" in capsys.readouterr().err
    assert not out.exists()


def test_trajectory_without_duration_exits_2(tmp_path, scene_file, capsys):
    """--stage trajectory with no --duration/--interval exits 2 naming the options."""
    out = tmp_path / "trajectory.nc"
    assert run(scene_file, "--stage", "trajectory", "--out", out) == 2
    assert "--duration" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("stage", ["compact", "settle"])
def test_missing_from_file_exits_2_naming_it(tmp_path, scene_file, capsys, stage):
    """A --from file that does not exist exits 2 and names the file."""
    missing = tmp_path / "no_such_settled.nc"
    out = tmp_path / "out.nc"
    assert run(scene_file, "--stage", stage, "--from", missing, "--out", out) == 2
    assert str(missing) in capsys.readouterr().err
    assert not out.exists()


def test_truncated_from_file_exits_2_naming_it(tmp_path, scene_file, capsys):
    """A truncated --from file exits 2 and names the file; nothing is written."""
    settled = tmp_path / "settled.nc"
    assert run(scene_file, "--stage", "settle", "--out", settled) == 0
    data = settled.read_bytes()
    cut = tmp_path / "cut.nc"
    cut.write_bytes(data[: len(data) // 2])
    capsys.readouterr()
    out = tmp_path / "compaction.nc"
    assert run(scene_file, "--stage", "compact", "--from", cut, "--out", out) == 2
    assert str(cut) in capsys.readouterr().err
    assert not out.exists()


def test_wrong_kind_of_from_file_exits_2(tmp_path, scene_file, capsys):
    """compact --from an initial (not settled) file exits 2 naming the file."""
    initial = tmp_path / "initial.nc"
    assert run(scene_file, "--stage", "generate", "--out", initial) == 0
    capsys.readouterr()
    out = tmp_path / "compaction.nc"
    assert run(scene_file, "--stage", "compact", "--from", initial, "--out", out) == 2
    assert str(initial) in capsys.readouterr().err
    assert not out.exists()


def test_log_file_gets_progress(tmp_path, scene_file):
    """--log FILE receives the progress lines (steps/s, KE) and the final 'wrote' line."""
    out, logfile = tmp_path / "settled.nc", tmp_path / "settle.log"
    assert run(scene_file, "--stage", "settle", "--out", out, "--log", logfile) == 0
    text = logfile.read_text()
    assert "steps/s" in text and "KE" in text
    assert str(out) in text


def test_progress_every_zero_reports_every_sample(tmp_path, scene_file):
    """--progress-every 0 logs a progress line at every sample of the run, not just at the end."""
    out, logfile = tmp_path / "settled.nc", tmp_path / "settle.log"
    assert run(scene_file, "--stage", "settle", "--out", out, "--log", logfile,
               "--progress-every", "0") == 0
    lines = [ln for ln in logfile.read_text().splitlines() if "steps/s" in ln]
    assert all("KE" in ln for ln in lines)
    # the settle runs ~1.8 s in samples of 0.01 s: well over a hundred samples
    assert len(lines) > 50, f"only {len(lines)} progress lines"


def test_quiet_logs_no_progress(tmp_path, scene_file):
    """-q keeps progress lines out of the log."""
    out, logfile = tmp_path / "settled.nc", tmp_path / "settle.log"
    assert run(scene_file, "--stage", "settle", "--out", out, "--log", logfile, "-q") == 0
    assert "steps/s" not in logfile.read_text()
    datasets.open_dataset(out, "settle")


def test_unfinished_settle_exits_1_and_keeps_last_good(tmp_path, capsys):
    """A settle that runs out of max_time exits 1, writes no output, keeps <stem>.lastgood.nc."""
    scene_file = write_scene(tmp_path / "short.yaml",
                             settle={"max_time": 0.05, "snapshot_times": []})
    out, logfile = tmp_path / "settled.nc", tmp_path / "settle.log"
    assert run(scene_file, "--stage", "settle", "--out", out, "--log", logfile) == 1
    err = capsys.readouterr().err
    assert "settle.max_time" in err and "settle.max_time" in logfile.read_text()
    assert not out.exists()
    lastgood = tmp_path / "settled.lastgood.nc"
    assert lastgood.exists()
    assert str(lastgood) in err
    ds = datasets.open_dataset(lastgood)
    state = datasets.state_from_dataset(ds)
    assert state["position"].shape == (12, 3)
    # the particles have been falling for 0.05 s, so the last good state is not the initial one
    initial = tmp_path / "initial.nc"
    assert run(scene_file, "--stage", "generate", "--out", initial) == 0
    assert (state["position"] != datasets.open_dataset(initial)["position"].values).any()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["short.yaml", "settle.log", "settled.lastgood.nc", "initial.nc"])


def test_missing_scene_file_exits_2_naming_it(tmp_path, capsys):
    """A scene file that does not exist exits 2 with a one-line message naming it (no traceback)."""
    missing = tmp_path / "no_such_scene.yaml"
    out = tmp_path / "out.nc"
    assert run(missing, "--stage", "generate", "--out", out) == 2
    assert str(missing) in capsys.readouterr().err
    assert not out.exists()


def test_invalid_yaml_exits_2_naming_it(tmp_path, capsys):
    """A scene file that is not valid YAML exits 2 naming the file."""
    bad = tmp_path / "broken.yaml"
    bad.write_text("particles: {count: 12\nmaterial: [\n")
    out = tmp_path / "out.nc"
    assert run(bad, "--stage", "generate", "--out", out) == 2
    assert str(bad) in capsys.readouterr().err
    assert not out.exists()


def test_consecutive_runs_keep_their_logs_apart(tmp_path, scene_file):
    """Two in-process runs with different --log files: the first log gets nothing from the
    second."""
    log_a, log_b = tmp_path / "a.log", tmp_path / "b.log"
    assert run(scene_file, "--stage", "generate", "--out", tmp_path / "a.nc", "--log", log_a) == 0
    text_a = log_a.read_text()
    assert "a.nc" in text_a
    assert run(scene_file, "--stage", "generate", "--out", tmp_path / "b.nc", "--log", log_b) == 0
    assert log_a.read_text() == text_a
    assert "b.nc" in log_b.read_text()
