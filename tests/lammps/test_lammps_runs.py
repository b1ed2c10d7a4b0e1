"""The lammps engine's stages (granular.lammps.runs, through granular.pipeline.simulation): the
same trajectory as this project's Verlet where the law is exact, the same datasets as the
engine's, settled and compacted on two MPI ranks with the physics' balances, and a clear stop
that writes nothing when LAMMPS fails or the run goes unstable."""

import numpy as np
import pytest
import yaml

from granular.analysis import stress
from granular.engine import runs as engine_runs
from granular.engine.engine import Engine
from granular.engine.status import InstabilityError, SettleError, SimulationError
from granular.io import datasets
from granular.lammps import deck
from granular.lammps import runs as lammps_runs
from granular.model import generate
from granular.model.scene import Scene
from granular.pipeline import simulation


@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_a_moving_top_wall_gives_the_engines_verlet_trajectory(mu):
    """Two spheres on the floor pressed by the top wall moving down for 0.05 s (LAMMPS: a
    plane region moved by a variable): positions and velocities as this project's velocity
    Verlet to rounding, from the same start and dt, bins isolating each radius."""
    sc = Scene.from_mapping({
        "particles": {"explicit": {"position": [[0.05, 0.05, 0.03], [0.12, 0.05, 0.0302]],
                                   "radius": [0.03, 0.0301], "overlap_tolerance": 0.1}},
        "box": {"lower": [0, 0, 0], "upper": [0.3, 0.3, None], "walls": ["z_min"]},
        "contact": {"friction": mu}, "integrator": {"scheme": "verlet"},
        "compact": {"duration": 0.05, "sample_interval": 0.01},
        "engine": {"name": "lammps", "ranks": 1, "stiffness_tolerance": 1e-6,
                   "wall_stiffness_tolerance": 1e-6}, "checkpoint": {"interval": None}})
    start = Engine(sc, generate.particles(sc)).full_state()
    ours = engine_runs.compact(sc, start)
    theirs, _ = lammps_runs.compact(sc, start)
    assert theirs.dt == ours.dt and np.allclose(theirs.time, ours.time, rtol=0, atol=1e-12)
    np.testing.assert_allclose(theirs.state["position"], ours.state["position"], rtol=0,
                               atol=1e-15)
    np.testing.assert_allclose(theirs.state["velocity"], ours.state["velocity"], rtol=0,
                               atol=1e-14)
    np.testing.assert_allclose(theirs.wall_position[:, 5], ours.wall_position[:, 5], rtol=0,
                               atol=1e-15)
    assert ours.wall_force[-1, 5, 2] > 0.5          # the wall presses by then
    # LAMMPS' wall forces are the step's own, at half-step velocities (docs/lammps.md)
    np.testing.assert_allclose(theirs.wall_force[-1, 5, 2], ours.wall_force[-1, 5, 2],
                               rtol=1e-3)


SMALL = {"particles": {"count": 60, "cell_size": 0.1}, "box": {"upper": [0.3, 0.3, None]},
         "contact": {"friction": 0.3}, "integrator": {"scheme": "verlet"},
         "settle": {"max_time": 6.0}, "compact": {"duration": 0.2},
         "engine": {"name": "lammps", "ranks": 2}}


@pytest.fixture(scope="module")
def on_two_ranks(tmp_path_factory):
    """The small frictional scene generated, settled and compacted on LAMMPS, 2 ranks."""
    tmp = tmp_path_factory.mktemp("lammps2")
    sc = Scene.from_mapping({"name": "small", **SMALL})
    simulation.run_generate(sc, tmp / "initial.nc")
    simulation.run_settle(sc, tmp / "settled.nc", initial=tmp / "initial.nc")
    simulation.run_compact(sc, tmp / "settled.nc", tmp / "compaction.nc")
    return sc, tmp


def test_two_ranks_settle_and_compact_into_the_engines_datasets(on_two_ranks):
    sc, tmp = on_two_ranks
    settled = datasets.open_dataset(tmp / "settled.nc", "settle")
    comp = datasets.open_dataset(tmp / "compaction.nc", "compact")
    assert settled.attrs["lammps_ranks"] == 2 and comp.attrs["engine"] == "lammps"
    assert "pair_style granular" in str(settled["lammps_deck"].values)
    assert settled["lammps_restart"].size > 0
    # settled as the rule says: below the threshold over the last window
    win = sc.settle.window_samples
    assert settled["kinetic_energy"].values[-win - 1:].max() < sc.settle.kinetic_energy_threshold
    # the engine's variables, and the parameters name the engine and LAMMPS' version
    ref = datasets.compaction_dataset(_engine_compaction(sc, tmp))
    assert set(ref.data_vars) <= set(comp.data_vars)
    assert '"lammps_version"' in comp.attrs["parameters"]
    # the compaction's balance: the floor and side walls carry the weight and the top wall
    assert np.abs(comp["equilibrium_error"].values[-1]) < 0.02
    assert (np.diag(comp["stress_eq1"].values[-1]) < 0).all()
    # the settled box at rest: Eq. 1's moment sum is the walls' and gravity's,
    # sum_c F (x) C over the wall contacts + sum_p m_p g (x) x_p, up to what still moves and
    # LAMMPS' half-step wall forces (docs/lammps.md)
    state = datasets.state_from_dataset(settled)
    moments = stress.particle_moments(state).sum(axis=0)
    wall = state["contact_second"] < 0
    rhs = np.einsum("ci,cj->ij", state["contact_force"][wall], state["contact_point"][wall])
    rhs += np.einsum("p,i,pj->ij", state["mass"], np.array(sc.gravity), state["position"])
    np.testing.assert_allclose(moments, rhs, rtol=0, atol=1e-3 * np.abs(moments).max())


def _engine_compaction(sc, tmp):
    state, _ = datasets.open_state(tmp / "settled.nc", ("settle",))
    short = sc.updated({"compact": {"duration": 0.02}, "engine": {"name": "granular"},
                        "checkpoint": {"interval": None}})
    return engine_runs.compact(short, state)


def test_the_compaction_continues_the_settles_tangential_histories(on_two_ranks):
    """From the settle's restart file the compaction starts with every contact of the settled
    state and its force (Eq. 1 at t = 0 is the settled state's), and the frictional packing
    stays at rest while the wall starts; from its data alone (the histories lost) it slips and
    gains kinetic energy."""
    sc, tmp = on_two_ranks
    state, _ = datasets.open_state(tmp / "settled.nc", ("settle",))
    short = sc.updated({"compact": {"duration": 0.02, "sample_interval": 0.01}})
    kept, _ = lammps_runs.compact(short, state, restart=datasets.restart_bytes(
        tmp / "settled.nc"))
    lost, _ = lammps_runs.compact(short, state)
    # (to the walls' recorded forces: the settle's last step's against the restart's own)
    np.testing.assert_allclose(kept.stress_eq1[0], stress.eq1(state), rtol=0,
                               atol=1e-4 * np.abs(stress.eq1(state)).max())
    assert kept.kinetic_energy[1] < 10 * sc.settle.kinetic_energy_threshold
    assert lost.kinetic_energy[1] > 10 * kept.kinetic_energy[1]


def test_a_lammps_error_stops_the_stage_and_writes_nothing(tmp_path, monkeypatch):
    sc = Scene.from_mapping({"name": "small", **SMALL, "engine": {"name": "lammps", "ranks": 1}})
    simulation.run_generate(sc, tmp_path / "initial.nc")
    real = deck.build

    def broken(*args, **kwargs):
        d = real(*args, **kwargs)
        d.setup.append("fix oops all no_such_fix_style")
        return d

    monkeypatch.setattr(deck, "build", broken)
    with pytest.raises(SimulationError, match="LAMMPS error.*no_such_fix_style"):
        simulation.run_settle(sc, tmp_path / "settled.nc", initial=tmp_path / "initial.nc")
    assert not (tmp_path / "settled.nc").exists()


def test_an_unstable_run_names_the_particle_and_the_time(tmp_path):
    sc = Scene.from_mapping({
        "particles": {"explicit": {"position": [[0.1, 0.1, 0.1], [0.2, 0.1, 0.1]],
                                   "radius": 0.03, "velocity": [[0, 0, 0], [0, 0, -2e3]]}},
        "box": {"lower": [0, 0, 0], "upper": [0.3, 0.3, None], "walls": ["z_min"]},
        "integrator": {"scheme": "verlet"}, "engine": {"name": "lammps", "ranks": 1}})
    with pytest.raises(InstabilityError, match=r"t = 0 s .*particle 1 moves .* more than its "
                                               r"radius"):
        simulation.run_settle(sc, tmp_path / "settled.nc")
    assert not (tmp_path / "settled.nc").exists()


def test_gear5_and_an_unreachable_tolerance_are_refused_before_any_run():
    from granular.model.scene import SceneError
    with pytest.raises(SceneError, match="integrator.scheme.*velocity Verlet"):
        Scene.from_mapping({"engine": {"name": "lammps"}})
    sc = Scene.from_mapping({"engine": {"name": "lammps", "wall_stiffness_tolerance": 1e-4},
                             "integrator": {"scheme": "verlet"}})
    with pytest.raises(deck.DeckError, match="engine.wall_stiffness_tolerance' = 0.0001"):
        deck.binning(sc, generate.particles(sc)["radius"])


def test_a_settle_out_of_time_keeps_its_last_state_and_writes_no_output(tmp_path):
    sc = Scene.from_mapping({"name": "small", **SMALL, "settle": {
        "max_time": 0.05, "window": 0.02, "snapshot_times": []}})
    simulation.run_generate(sc, tmp_path / "initial.nc")
    with pytest.raises(SettleError, match=r"settle.max_time = 0.05 s.*Last good state written "
                                          r"to .*settled.lastgood.nc"):
        simulation.run_settle(sc, tmp_path / "settled.nc", initial=tmp_path / "initial.nc")
    assert not (tmp_path / "settled.nc").exists()
    kept = datasets.open_dataset(tmp_path / "settled.lastgood.nc")
    assert kept.sizes["particle"] == 60 and kept.sizes["contact"] > 0


def test_a_rank_that_dies_stops_the_stage_with_its_exit_code(tmp_path):
    """No series from the worker (the ranks died, or MPI did not start): the stage stops
    naming the exit code."""
    with pytest.raises(SimulationError, match=r"stopped with exit code 3 .*a rank died"):
        lammps_runs.launch({"mode": "settle"}, 2, str(tmp_path), "settle",
                           launcher="sh -c 'exit 3' --")


def test_a_killed_lammps_settle_resumes_from_its_checkpoint(tmp_path):
    """A settle killed (its process group, LAMMPS' ranks with it) after its first checkpoint
    leaves ``settled.nc.lammps/`` with a restart file and the series; the rerun resumes there,
    says so, removes the folder, and settles as an uninterrupted run does: the samples up to
    the checkpoint are the killed run's, bit for bit, and those after it follow the whole
    run's (LAMMPS goes on from its binary restart with the histories; its atoms re-sorted, the
    sums go in another order, a rounding difference that the chaotic settling grows later)."""
    import os
    import signal
    import subprocess
    import sys
    import time
    scene = tmp_path / "scene.yaml"
    scene.write_text(yaml.safe_dump({**SMALL, "engine": {"name": "lammps", "ranks": 1},
                                     "checkpoint": {"interval": 0.2}}))
    run = [sys.executable, "-m", "granular.cli", "run", str(scene)]
    subprocess.run(run + ["--stage", "generate", "--out", str(tmp_path / "initial.nc"), "-q"],
                   check=True)
    settle = run + ["--stage", "settle", "--from", str(tmp_path / "initial.nc")]
    ckpt = tmp_path / "killed.nc.lammps" / "ckpt.json"
    proc = subprocess.Popen(settle + ["--out", str(tmp_path / "killed.nc")],
                            start_new_session=True, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while not ckpt.exists() and proc.poll() is None and time.time() - t0 < 120:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert ckpt.exists() and not (tmp_path / "killed.nc").exists()
    log = tmp_path / "resume.log"
    subprocess.run(settle + ["--out", str(tmp_path / "killed.nc"), "--log", str(log)],
                   check=True, stderr=subprocess.DEVNULL)
    assert "resuming from checkpoint at t = " in log.read_text()
    assert not (tmp_path / "killed.nc.lammps").exists()
    subprocess.run(settle + ["--out", str(tmp_path / "whole.nc"), "-q"], check=True)
    a = datasets.open_dataset(tmp_path / "killed.nc", "settle")
    b = datasets.open_dataset(tmp_path / "whole.nc", "settle")
    assert a.attrs["dataset_id"] == b.attrs["dataset_id"]
    k = int(round(0.2 / 0.01))                  # the first checkpoint's sample
    ka, kb = a["kinetic_energy"].values, b["kinetic_energy"].values
    np.testing.assert_array_equal(ka[:k + 1], kb[:k + 1])
    np.testing.assert_allclose(ka[k + 1:k + 6], kb[k + 1:k + 6], rtol=1e-4)
