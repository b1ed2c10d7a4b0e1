"""Cluster support: the jobs' resource requests, and the workflow through a real SLURM cluster.

The integration test starts a single-node SLURM cluster on this machine
(tests/workflow/slurm_cluster.py: munged, slurmctld and slurmd in a temporary folder, run as
root), runs part of the smoke config (both scenes up to compaction and one figure) with
workflow/profiles/slurm, and checks that every rule ran as a SLURM job, that a job killed on
the cluster is resubmitted and resumes from its checkpoint, and that the data equal a local
run's. Where SLURM, munge or the executor plugin is missing, or the daemons do not start, it is
skipped with the reason.
"""

import math
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import xarray as xr
import yaml

from granular.engine.engine import Engine
from granular.model import generate
from granular.model.memory import memory_estimate
from granular.model.scene import Scene
from granular.pipeline import checkpoint, resources, simulation
from granular.pipeline.params import parameters, scene_from_params
from granular.pipeline.plan import plan

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from slurm_cluster import SlurmCluster, Unavailable  # noqa: E402
from test_workflow import copy_workflow  # noqa: E402

TARGETS = ("results/smoke/smoke_mu0/compaction.nc", "results/smoke/smoke_mu0.3/compaction.nc",
           "results/smoke/smoke_mu0.3/figures/fig4-7_reactions.png")
EXPECTED_JOBS = {"settle": 2, "compact": 2, "figure": 1}
KILLED = ("settle", "smoke_mu0")     # the job the test kills on the cluster, once


# ----------------------------------------------------------------- resource requests


def _scene(**sections):
    return Scene.from_mapping(sections)


def test_bigger_scene_asks_for_more_time_and_memory():
    """Runtime and memory grow with the particle count, friction and the simulated time;
    the runtime follows steps x particles / throughput."""
    small, big = _scene(particles={"count": 20_000}), _scene(particles={"count": 200_000})
    a, b = resources.job_resources(small, "settle"), resources.job_resources(big, "settle")
    assert b["runtime"] > a["runtime"] and b["mem_mb"] > a["mem_mb"]
    fric = resources.job_resources(_scene(particles={"count": 200_000},
                                          contact={"friction": 0.3}), "settle")
    assert fric["runtime"] > b["runtime"] and fric["mem_mb"] > b["mem_mb"]
    longer = resources.job_resources(_scene(particles={"count": 200_000},
                                            settle={"max_time": 60.0}), "settle")
    assert longer["runtime"] > b["runtime"]
    assert resources.job_resources(big, "compact")["runtime"] < b["runtime"]   # 1 s vs 30 s
    # the model itself: safety x steps x N / throughput + start-up, in minutes
    dt = resources.time_step_estimate(big)
    seconds = (resources.STARTUP_S + resources.RUNTIME_SAFETY * 30.0 / dt * 200_000
               / resources.THROUGHPUT[False])
    assert b["runtime"] == max(resources.RUNTIME_FLOOR_MIN, math.ceil(seconds / 60))
    mem = resources.BASELINE_MB + memory_estimate(200_000, False, 6) / 2 ** 20
    assert mem <= b["mem_mb"] < mem + 100


def test_the_longest_chain_starts_first():
    """A job's priority is the kernel seconds left on its scene's chain: generate and settle
    carry the settle and the compaction, the compaction itself alone; ten times the
    particles (same density, so the same dt) is ten times the priority."""
    small, big = (_scene(particles={"count": n, "total_mass": None}) for n in (20_000, 200_000))
    for scene in (small, big):
        gen, settle, compact = (resources.job_priority(scene, s)
                                for s in ("generate", "settle", "compact"))
        dt = resources.time_step_estimate(scene)
        n, rate = scene.n_particles, resources.THROUGHPUT[False]
        assert compact == round(scene.compact.duration / dt * n / rate)
        assert gen == settle == round((scene.settle.max_time + scene.compact.duration)
                                      / dt * n / rate)
        assert settle > compact > 0
    assert resources.time_step_estimate(big) == resources.time_step_estimate(small)
    ratio = resources.job_priority(big, "settle") / resources.job_priority(small, "settle")
    assert ratio == pytest.approx(10.0, rel=1e-3)


def test_long_runs_of_large_scenes_ask_for_threads():
    """One thread per PARTICLES_PER_THREAD particles for a job whose one-core kernel time
    passes PARALLEL_MIN_SECONDS, capped at MAX_JOB_THREADS; short or small jobs stay serial
    (bit for bit a serial local run), and so does every stage that does not simulate."""
    per = resources.PARTICLES_PER_THREAD
    long_settle = {"max_time": 60.0}
    two = _scene(particles={"count": 2 * per}, contact={"friction": 0.3}, settle=long_settle)
    assert resources.job_resources(two, "settle")["threads"] == 2
    assert resources.job_resources(two, "generate")["threads"] == 1      # nothing to simulate
    assert resources.job_resources(two, "figure")["threads"] == 1
    huge = _scene(particles={"count": 200_000}, settle=long_settle)
    assert resources.job_resources(huge, "settle")["threads"] == resources.MAX_JOB_THREADS
    small = _scene(particles={"count": per - 1}, contact={"friction": 0.3}, settle=long_settle)
    assert resources.job_resources(small, "settle")["threads"] == 1
    # the same large scene with a settling short enough to stay under the threshold
    dt = resources.time_step_estimate(two)
    short = (0.5 * resources.PARALLEL_MIN_SECONDS * resources.THROUGHPUT[True] * dt
             / two.n_particles)
    brief = _scene(particles={"count": 2 * per}, contact={"friction": 0.3},
                   settle={"max_time": short})
    assert resources.job_resources(brief, "settle")["threads"] == 1
    assert resources.job_threads(2 * per, resources.PARALLEL_MIN_SECONDS) == 2
    assert resources.job_threads(2 * per, resources.PARALLEL_MIN_SECONDS * 0.999) == 1


def test_a_local_job_takes_at_most_half_the_cores():
    """In a local run a job asks Snakemake for at most half the cores (at least one), so it
    need not wait for every core to be free; the job still cuts its kernels into the plan's
    blocks (set_job_threads), whatever the cores. A LAMMPS job keeps its ranks."""
    per = resources.PARTICLES_PER_THREAD
    long_settle = {"max_time": 60.0}
    four = _scene(particles={"count": 4 * per}, contact={"friction": 0.3}, settle=long_settle)
    assert [resources.local_threads(four, "settle", c) for c in (None, 1, 2, 3, 4, 8, 64)] \
        == [4, 1, 1, 1, 2, 4, 4]
    assert resources.local_threads(four, "figure", 64) == 1
    try:
        assert simulation.set_job_threads(four, "settle", 1) == 4
        assert simulation.threads() == 1
    finally:
        simulation.set_threads(None)
    ranks = _scene(particles={"count": 4 * per}, engine={"name": "lammps", "ranks": 2},
                   integrator={"scheme": "verlet"})
    assert resources.local_threads(ranks, "settle", 2) == 2


def test_tiny_scene_gets_the_floor():
    """A smoke-sized scene asks for the floor of runtime and about the Python baseline."""
    tiny = _scene(particles={"count": 24, "total_mass": None}, box={"upper": [0.3, 0.2, None]},
                  settle={"max_time": 10.0})
    for stage in ("generate", "settle", "compact", "figure"):
        r = resources.job_resources(tiny, stage)
        assert r["runtime"] == resources.RUNTIME_FLOOR_MIN, stage
        assert resources.BASELINE_MB <= r["mem_mb"] <= resources.BASELINE_MB + 100, stage


def test_retries_ask_for_more():
    """Attempt k asks for k times the runtime and 1.5^(k-1) times the memory."""
    sc = _scene(particles={"count": 100_000}, contact={"friction": 0.3})
    one, three = (resources.job_resources(sc, "settle", attempt=k) for k in (1, 3))
    assert three["runtime"] == 3 * one["runtime"]
    assert three["mem_mb"] >= 2.25 * one["mem_mb"] - 100


def test_time_step_estimate_matches_the_engine():
    """The representative-particle time step is the engine's to within 1 %, generated or
    explicit scenes alike, and an explicit dt is taken as given."""
    for sc in (_scene(), _scene(particles={"count": 8000, "radius_min": 0.019,
                                           "radius_max": 0.022})):
        engine_dt = Engine(sc, generate.particles(sc)).dt
        assert resources.time_step_estimate(sc) == pytest.approx(engine_dt, rel=0.01)
    assert resources.time_step_estimate(_scene(integrator={"dt": 5e-5})) == 5e-5


def test_workflow_jobs_carry_the_scene_resources(tmp_path):
    """A dry run with the SLURM profile lists each simulation job with its scene's threads,
    mem_mb and runtime: those of granular.pipeline.resources.job_resources for that scene (with the
    default time step the sweep's settles all fit the runtime floor)."""
    pytest.importorskip("snakemake_executor_plugin_slurm",
                        reason="snakemake-executor-plugin-slurm not installed")
    wd = copy_workflow(tmp_path)
    proc = _snakemake(wd, "-n", "--workflow-profile", "workflow/profiles/slurm",
                      "--executor", "dryrun")
    out = proc.stdout
    jobs = re.findall(r"rule (\w+):\n(?:    .*\n)*?    output: (\S+)\n(?:    .*\n)*?"
                      r"    resources: (.*)\n", out)
    settle = {path: res for rule, path, res in jobs if rule == "settle"}
    runtime = {p: int(re.search(r"runtime=(\d+)", r).group(1)) for p, r in settle.items()}
    mem = {p: int(re.search(r"mem_mb=(\d+)", r).group(1)) for p, r in settle.items()}
    from snakemake.utils import update_config, validate
    config = {}
    update_config(config, yaml.safe_load((wd / "config/config.yaml").read_text()))
    validate(config, str(wd / "workflow/schemas/config.schema.yaml"))
    p = plan(config)
    for key in ("sweeps/default/mu0.3_N1980_s1", "sweeps/default/mu0.3_N8000_s1", "paper_mu0"):
        want = resources.job_resources(p.scenes[key], "settle")
        path = f"results/{p.owner(key, 'settled')}/settled.nc"   # (N1980: paper_mu0.3's)
        assert (runtime[path], mem[path]) == (want["runtime"], want["mem_mb"]), key
    small, large = (f"results/{p.owner(f'sweeps/default/mu0.3_N{n}_s1', 'settled')}/settled.nc"
                    for n in (1980, 8000))
    assert runtime[small] == resources.RUNTIME_FLOOR_MIN <= runtime[large]
    assert mem[large] >= mem[small]


def test_a_login_node_smaller_than_the_nodes_plans_what_they_hold(tmp_path):
    """A sweep case of 40 million particles needs more memory than this machine (the login
    node here) has: the dry run with the SLURM profile plans it, asking the cluster for its
    estimate, instead of refusing it (the job checks its own allocation where it runs)."""
    pytest.importorskip("snakemake_executor_plugin_slurm",
                        reason="snakemake-executor-plugin-slurm not installed")
    from granular.model.memory import available_memory
    wd = copy_workflow(tmp_path)
    (wd / "config" / "huge.yaml").write_text(yaml.safe_dump({
        "run": [], "run_sweeps": ["huge"], "studies": {"enabled": False},
        "sweeps": {"huge": {"friction": [0.3], "count": [40_000_000]}}}))
    proc = _snakemake(wd, "-n", "--workflow-profile", "workflow/profiles/slurm",
                      "--executor", "dryrun", "--configfile", "config/huge.yaml")
    mem = [int(m) for m in re.findall(r"rule settle:\n(?:    .*\n)*?    resources: .*mem_mb=(\d+)",
                                      proc.stdout)]
    assert len(mem) == 1 and mem[0] * 2 ** 20 > available_memory()


# ----------------------------------------------------------------- the SLURM cluster


def _snakemake(cwd, *args, env=None, timeout=600):
    proc = subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture(scope="module")
def cluster(request):
    """A running single-node SLURM cluster, stopped (daemons killed by PID) at the end."""
    try:
        import snakemake_executor_plugin_slurm  # noqa: F401
    except ImportError as exc:
        pytest.skip(f"snakemake-executor-plugin-slurm not installed ({exc}): "
                    "pip install -e '.[test]'")
    # a short folder: the munge socket's path must fit a Unix socket address
    root = Path(tempfile.mkdtemp(prefix="slurm", dir="/tmp"))
    c = SlurmCluster(root)
    request.addfinalizer(lambda: (c.stop(), shutil.rmtree(root, ignore_errors=True)))
    try:
        c.start()
    except Unavailable as exc:
        pytest.skip(f"no SLURM test cluster on this machine: {exc}")
    return c


def _workflow_scene(wd, key, stage):
    """The scene a rule of ``stage`` runs for scene ``key`` with the smoke config."""
    from snakemake.utils import update_config, validate
    config = {}
    for f in ("config/config.yaml", "config/smoke.yaml"):
        update_config(config, yaml.safe_load((wd / f).read_text()))
    validate(config, str(wd / "workflow/schemas/config.schema.yaml"))
    sc = plan(config).scenes[key]
    return scene_from_params(parameters(sc, stage), sc.name)


class _Killed(Exception):
    pass


def _leave_checkpoint(monkeypatch, scene, out):
    """Run the settling of ``scene`` (its particles generated, as in the workflow's job)
    until its first checkpoint is written
    to ``<out>.checkpoint.npz``, then stop it as a kill would: no output, checkpoint kept."""
    real = checkpoint.Checkpoint.save

    def save(self, snapshot, stage, time):
        real(self, snapshot, stage, time)
        raise _Killed
    with monkeypatch.context() as m:
        m.setattr(checkpoint.Checkpoint, "save", save)
        with pytest.raises(_Killed):
            simulation.run_settle(scene, out)
    assert Path(f"{out}.checkpoint.npz").exists() and not Path(out).exists()


def _slurm_jobs(wd):
    """``{job id: (rule, wildcards)}`` from the executor's log folder
    (.snakemake/slurm_logs/rule_<rule>/<wildcards>/<job id>.log)."""
    jobs = {}
    for log in (wd / ".snakemake" / "slurm_logs").glob("rule_*/*/*.log"):
        jobs[log.stem] = (log.parent.parent.name[len("rule_"):], log.parent.name)
    return jobs


def test_workflow_on_slurm_matches_a_local_run(cluster, tmp_path, monkeypatch):
    """The smoke scenes up to compaction and one figure, through the SLURM executor with the
    workflow's profile: every rule runs as a SLURM job that completes; the settling of one
    scene, left with a checkpoint as by an earlier killed attempt, is killed on the cluster
    once more (scancel) and resubmitted by Snakemake's retries with twice the runtime, and
    resumes from its checkpoint; the netCDF data equal a local run's."""
    local, slurm = copy_workflow(tmp_path / "local"), copy_workflow(tmp_path / "slurm")
    config = ("--configfile", "config/smoke.yaml")

    t0 = time.time()
    _snakemake(local, *TARGETS, "-c", "2", *config)
    local_wall = time.time() - t0

    # an earlier attempt killed after its first checkpoint
    rule, key = KILLED
    out = slurm / f"results/smoke/{key}/settled.nc"
    out.parent.mkdir(parents=True)
    _leave_checkpoint(monkeypatch, _workflow_scene(slurm, key, rule), out)

    args = [*TARGETS, "--workflow-profile", "workflow/profiles/slurm", *config, "--jobs", "4",
            # no slurmdbd here: squeue reports job states (MinJobAge = 300 s); poll fast
            "--slurm-status-command", "squeue", "--slurm-init-seconds-before-status-checks",
            "1", "--seconds-between-status-checks", "1", "--latency-wait", "5",
            "--slurm-keep-successful-logs"]
    t0 = time.time()
    proc = subprocess.Popen([sys.executable, "-m", "snakemake", *args], cwd=slurm,
                            env=cluster.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    killed = None
    try:
        while proc.poll() is None and time.time() - t0 < 480:
            if killed is None:
                for jobid, comment, state in cluster.queue():
                    if comment == f"rule_{rule}_wildcards_{key}" and state == "RUNNING":
                        cluster.run("scancel", jobid)
                        killed = jobid
            time.sleep(0.2)
        if proc.poll() is None:
            proc.kill()
        output = proc.communicate(timeout=30)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
    slurm_wall = time.time() - t0
    assert proc.returncode == 0, f"SLURM run failed:\n{output}\n{cluster.diagnostics()}"
    assert killed is not None, f"the {rule} job of {key} was never seen running:\n{output}"

    # every rule ran as a SLURM job, and SLURM completed each but the one killed
    jobs = _slurm_jobs(slurm)
    records = {r["JobId"]: r for r in cluster.completed_jobs()}
    submitted = re.findall(r"submitted with SLURM jobid (\d+)", output)
    assert sorted(submitted) == sorted(jobs), (submitted, jobs)
    counts = {}
    for _jobid, (r, _) in jobs.items():
        counts[r] = counts.get(r, 0) + 1
    assert counts == {**EXPECTED_JOBS, rule: EXPECTED_JOBS[rule] + 1}, counts
    assert set(records) == set(jobs), (records.keys(), jobs)
    states = {j: records[j]["JobState"] for j in jobs}
    assert states[killed] == "CANCELLED" and jobs[killed] == KILLED
    assert all(s == "COMPLETED" for j, s in states.items() if j != killed), states
    retry = [j for j in jobs if jobs[j] == KILLED and j != killed]
    assert len(retry) == 1 and int(retry[0]) > int(killed)
    assert int(records[retry[0]]["TimeLimit"]) == 2 * int(records[killed]["TimeLimit"])
    assert "Trying to restart job" in output

    # the resubmitted settling resumed from the checkpoint, which it removed when done
    log = (slurm / f"results/smoke/{key}/logs/{rule}.log").read_text()
    assert "resuming from checkpoint" in log, log
    assert not Path(f"{out}.checkpoint.npz").exists()

    # the same data as the local run
    a, b = local / "results", slurm / "results"
    files = sorted(p.relative_to(a) for p in a.rglob("*.nc"))
    assert files == sorted(p.relative_to(b) for p in b.rglob("*.nc")) and len(files) == 4
    for rel in files:
        with xr.open_dataset(a / rel) as x, xr.open_dataset(b / rel) as y:
            xr.testing.assert_equal(x, y)        # values, dims, coordinates
            for name in x.variables:             # variable attributes (globals differ: created)
                assert x[name].attrs == y[name].attrs, (rel, name)
            assert x.attrs["dataset_id"] == y.attrs["dataset_id"], rel
    assert (b / "smoke/smoke_mu0.3/figures/fig4-7_reactions.png").stat().st_size > 0

    summary = ", ".join(f"{j} {jobs[j][0]}[{jobs[j][1]}] {states[j]}"
                        for j in sorted(jobs, key=int))
    print(f"\nSLURM jobs: {summary}\nwall time: local {local_wall:.0f} s (-c 2), "
          f"SLURM {slurm_wall:.0f} s")


def test_a_job_checks_the_memory_of_its_own_allocation(cluster, tmp_path):
    """A scene whose estimate (about 480 MB) exceeds its job's allocation (100 MB, set for the
    rule): the plan submits it, and the job refuses at its start, naming the key, the
    estimate and the memory it was given, before it allocates anything."""
    wd = copy_workflow(tmp_path / "wd")
    (wd / "config" / "big.yaml").write_text(yaml.safe_dump({
        "run": ["big"], "run_sweeps": [], "studies": {"enabled": False},
        "scenes": {"big": {"scene": {"particles": {"count": 150_000}, "contact":
                                     {"friction": 0.3}}, "outputs": ["initial"]}}}))
    args = ["results/big/initial.nc", "--workflow-profile", "workflow/profiles/slurm",
            "--configfile", "config/big.yaml", "--set-resources", "generate:mem_mb=100",
            "--retries", "0", "--jobs", "1", "--slurm-status-command", "squeue",
            "--slurm-init-seconds-before-status-checks", "1",
            "--seconds-between-status-checks", "1", "--latency-wait", "5"]
    proc = subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=wd, env=cluster.env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0
    log = (wd / "results/big/logs/generate.log").read_text()
    assert "'particles.count' = 150000 is too large" in log, log
    assert "0.1 GiB is available to it" in log and "SLURM job's allocation" in log, log
    assert not (wd / "results/big/initial.nc").exists()


def test_a_lammps_member_on_two_tasks_runs_through_the_clusters_mpi(cluster, tmp_path):
    """A frictional smoke scene settled by LAMMPS on two ranks, through the SLURM profile: the
    rule asks for two tasks of one CPU (an MPI job: the executor runs the script in the
    allocation, without its own srun), the job starts its ranks with ``srun --mpi=pmi2`` (the
    launcher inside an allocation), and the dataset records the two ranks MPI ran."""
    wd = copy_workflow(tmp_path / "wd")
    (wd / "config" / "engines.yaml").write_text(yaml.safe_dump(
        {"studies": {"engines": {"ranks": [2], "seeds": 2}}}))
    target = "results/smoke/studies/engines/lammps-2ranks/smoke_mu0.3/s1/settled.nc"
    args = [target, "--workflow-profile", "workflow/profiles/slurm", "--configfile",
            "config/smoke.yaml", "config/engines.yaml", "--jobs", "2",
            "--slurm-status-command", "squeue", "--slurm-init-seconds-before-status-checks",
            "1", "--seconds-between-status-checks", "1", "--latency-wait", "5",
            "--slurm-keep-successful-logs"]
    proc = subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=wd, env=cluster.env,
                          capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0, f"{proc.stdout}\n{proc.stderr}\n{cluster.diagnostics()}"
    settled = xr.open_dataset(wd / target)
    assert settled.attrs["engine"] == "lammps" and settled.attrs["lammps_ranks"] == 2
    jobs = _slurm_jobs(wd)
    records = {r["JobId"]: r for r in cluster.completed_jobs()}
    settle = [j for j, (rule, _) in jobs.items() if rule == "settle"]
    assert len(settle) == 1 and records[settle[0]]["JobState"] == "COMPLETED"
    assert int(records[settle[0]]["ProcCnt"]) == 2, records[settle[0]]
    log = (wd / "results/smoke/studies/engines/lammps-2ranks/smoke_mu0.3/s1/logs/settle.log")
    assert "2 ranks" in log.read_text()
