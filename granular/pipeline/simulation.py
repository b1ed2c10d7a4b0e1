"""The stages that simulate, as file-to-file steps: generate, settle, compact and a sampled
trajectory (the command line and the workflow's rule scripts call these).

Each stage checks its scene against the memory it may use where it runs
(:func:`granular.model.memory.check_memory`), reads its parent dataset (if any), runs the
engine, and writes its own dataset atomically with provenance (:mod:`granular.io.datasets`:
its stage's code fingerprint included, :mod:`granular.io.provenance`). A stage that fails writes no
output; when a run was stopped by the guard or ran out of time, its last good state goes to
``<out stem>.lastgood.nc`` beside the output, for inspection. Settle and compact checkpoint
themselves (:mod:`granular.pipeline.checkpoint`) and resume after a kill.

The engine, and numba with it, is imported by the functions that run it, not with this
module: generating particles that touch nothing needs neither
(:func:`granular.engine.initial.contact_free_state`), and a job's start is most of its time.
"""

import json
import logging
import os
import shutil

import numpy as np

from ..engine.initial import contact_free_state
from ..engine.status import SimulationError
from ..io import datasets
from ..model import generate
from ..model.memory import check_memory
from .checkpoint import Checkpoint, load_state, save_state
from .params import STOP_RULE, parameters, scene_from_params, stage_code, trajectory

__all__ = ["set_threads", "set_job_threads", "run_generate", "run_settle", "run_compact",
           "run_trajectory", "resume_path"]

log = logging.getLogger("granular")


_JOB_THREADS = [1]


def threads():
    """The thread count the job was given (:func:`set_threads`; 1 by default): a lammps
    run's MPI ranks when the scene names none."""
    return _JOB_THREADS[0]


def set_threads(n):
    """The kernels' thread count (:func:`granular.engine.parallel.set_threads`), kept as the
    job's (:func:`threads`)."""
    from ..engine import parallel
    _JOB_THREADS[0] = max(1, int(n or 1))
    return parallel.set_threads(n)


def set_job_threads(scene, stage, cores):
    """A workflow job's threads: the kernels cut the work into the blocks of the scene's plan
    (:func:`granular.pipeline.resources.job_resources`' threads: from its size and run length)
    and run them on at most ``cores`` threads (Snakemake's ``threads``), so that the dataset
    does not depend on the cores the run had (:mod:`granular.engine.parallel`); a LAMMPS job
    runs ``cores`` ranks when its scene names none. Returns the blocks."""
    from ..engine import parallel
    from .resources import job_resources
    _JOB_THREADS[0] = max(1, int(cores or 1))
    parallel.set_cores(cores)
    return parallel.set_threads(job_resources(scene, stage)["threads"])


def _threads_noted(ds):
    """``ds`` with the kernels' thread count as the attribute ``kernel_threads``: runs on
    different counts differ by the order of floating-point summation
    (:mod:`granular.engine.parallel`)."""
    from ..engine.parallel import threads
    return ds.assign_attrs(kernel_threads=threads())


def _lastgood_path(out):
    stem, _ = os.path.splitext(os.fspath(out))
    return stem + ".lastgood.nc"


def _keep_last_good(err, scene, stage, out, parents):
    if err.last_good is not None and "contact_first" in err.last_good:
        path = _lastgood_path(out)
        datasets.write(datasets.state_dataset(err.last_good), path, stage + "-failed",
                       parameters(scene, stage), parents,
                       title=f"granular {stage}: last good state of a failed run",
                       code=stage_code(stage))
        return path
    return None


def guarded(scene, stage, out, parents, fn):
    """``fn()``, keeping the last good state of a run that fails (``<out stem>.lastgood.nc``,
    named in the error) and writing nothing else."""
    try:
        return fn()
    except SimulationError as err:
        kept = _keep_last_good(err, scene, stage, out, parents)
        if kept:
            raise type(err)(f"{err} Last good state written to {kept}.", err.last_good,
                            err.failure) from None
        raise


def checkpoint_for(scene, stage, out, parents):
    """The checkpoint of a stage writing ``out``: ``<out>.checkpoint.npz``, keyed by the
    stage's dataset id (its parameters and parents), every ``checkpoint.interval``."""
    return Checkpoint(os.fspath(out) + ".checkpoint.npz",
                      datasets.dataset_id(stage, parameters(scene, stage), parents,
                                          stage_code(stage)),
                      scene.checkpoint.interval)


def _checkpointed(scene, stage, out, parents, fn, write):
    """Run ``fn(checkpoint)`` and ``write(result)``; the checkpoint is removed once the
    output is written or the run has failed for good, and kept when the process is killed
    or interrupted (Ctrl-C), for the rerun to resume from."""
    ckpt = checkpoint_for(scene, stage, out, parents)
    try:
        result = guarded(scene, stage, out, parents, lambda: fn(ckpt))
    except SimulationError:
        ckpt.remove()
        raise
    did = write(result)
    ckpt.remove()
    return did


def run_generate(scene, out):
    """Write ``initial.nc``: the generated (or explicit) particles and their contacts (from
    the engine's first force evaluation, unless every gap is clearly open)."""
    state = _initial_state(scene, None)
    return datasets.write(datasets.state_dataset(state), out, "generate",
                          parameters(scene, "generate"), title=f"{scene.name}: initial state",
                          code=stage_code("generate"))


def _initial_state(scene, particles):
    """The full state of ``particles`` (generated when None), as ``initial.nc`` holds it."""
    particles = generate.particles(scene) if particles is None else particles
    state = contact_free_state(scene, particles)
    if state is None:
        from ..engine.engine import Engine
        state = Engine(scene, particles).full_state()
    return state


def _lammps_written(ds, run):
    """``ds`` with a LAMMPS run's attributes and deck (:mod:`granular.lammps.runs`) and, for a
    settle, its restart file."""
    from ..lammps.runs import attributes
    ds = ds.assign_attrs(attributes(run))
    ds["lammps_deck"] = datasets.variable("lammps_deck", run.deck)
    if run.restart is not None:
        ds["lammps_restart"] = datasets.variable("lammps_restart",
                                                 np.frombuffer(run.restart, dtype=np.uint8))
    return ds


def _on_lammps(scene, stage, out, parents, fn, make):
    """Run ``fn(workdir, key)`` (a :mod:`granular.lammps.runs` stage working in
    ``<out>.lammps/``, which holds its checkpoints under the stage's dataset id ``key``) and
    write ``make(result)``. The folder is removed once the output is written or the run has
    failed for good (its last good state kept as the engine's is), and kept when the process
    is killed, for the rerun to resume from."""
    workdir = os.fspath(out) + ".lammps"
    key = datasets.dataset_id(stage, parameters(scene, stage), parents, stage_code(stage))
    try:
        result = guarded(scene, stage, out, parents, lambda: fn(workdir, key))
    except SimulationError:
        shutil.rmtree(workdir, ignore_errors=True)
        raise
    did = datasets.write(make(result), out, stage, parameters(scene, stage), parents,
                         title=f"{scene.name}: {stage} on LAMMPS", code=stage_code(stage))
    shutil.rmtree(workdir, ignore_errors=True)
    return did


def resume_path(settled):
    """Where a settling keeps its end for the settlings that continue it (``keep``):
    ``<settled>.resume.npz``, beside its ``settled.nc``."""
    return os.fspath(settled) + ".resume.npz"


def _continued_id(scene, settled):
    """The dataset id of ``settled``, a settled state that ``scene``'s settling may continue:
    this engine's, of ``scene``'s trajectory (:func:`granular.pipeline.params.trajectory`)
    with a rule that ``scene``'s stops after; else a
    :class:`~granular.io.datasets.DatasetError` saying why."""
    ds = datasets.open_dataset(settled, ("settle",))
    if scene.engine.name == "lammps":
        raise datasets.DatasetError(f"{settled}: a LAMMPS settling continues no other")
    theirs = json.loads(ds.attrs["parameters"])
    mine = json.loads(json.dumps(parameters(scene, "settle"), default=str))
    if trajectory(mine) != trajectory(theirs) \
            or not scene.settle.stops_after(scene_from_params(theirs, "continued").settle):
        raise datasets.DatasetError(
            f"{settled}: not a settling that {scene.name!r} continues: its parameters must be "
            f"this scene's but for settle's {', '.join(STOP_RULE)}, with a rule that this one's "
            "stops after (granular.model.scene.Settle.stops_after)")
    return ds.attrs["dataset_id"]


def run_settle(scene, out, initial=None, progress_every=5.0, launcher=None, continues=None,
               keep=False):
    """Write ``settled.nc`` from ``initial`` (a state file) or from freshly generated
    particles, resuming from ``<out>.checkpoint.npz`` when a killed run left one. A lammps
    scene's ranks start by ``launcher`` (:func:`granular.lammps.runs.launcher_command`).

    ``continues``: the ``settled.nc`` of another settling of this scene on this engine whose
    rule this one's stops after (:meth:`granular.model.scene.Settle.stops_after`; the plan
    pairs them). The run continues from that one's end, which its ``keep`` left in
    :func:`resume_path`; without that file (or with one of another dataset) it settles from
    the start to the same bits, only slower. Either way that file is the dataset's parent.
    ``keep``: leave this run's end in :func:`resume_path` of ``out``."""
    check_memory(scene)                 # here, where the job runs (granular.pipeline.plan)
    parents, particles, start = (), None, None
    if initial is not None:
        particles, pid = datasets.open_state(initial, ("generate",))
        parents = (pid,)
    if continues is not None:
        pid = _continued_id(scene, continues)
        parents, start = (pid,), load_state(resume_path(continues), pid)
        if start is not None:
            log.info("continuing the settling of %s from t = %.4f s", continues,
                     float(start[1]["time"][-1]))
    if scene.engine.name == "lammps":
        from ..lammps import runs as lammps_runs
        return _on_lammps(
            scene, "settle", out, parents,
            lambda workdir, key: lammps_runs.settle(scene, _initial_state(scene, particles),
                                                    progress_every, threads(), launcher,
                                                    workdir, key),
            lambda r: _lammps_written(datasets.settle_dataset(r[0]), r[1]))
    from ..engine import runs

    def write(result):
        did = datasets.write(_threads_noted(datasets.settle_dataset(result)), out, "settle",
                             parameters(scene, "settle"), parents,
                             title=f"{scene.name}: settled state", code=stage_code("settle"))
        if keep:
            save_state(resume_path(out), did, *result.end)
        return did
    return _checkpointed(
        scene, "settle", out, parents,
        lambda ck: runs.settle(scene, particles, progress_every, ck, start, keep), write)


def run_compact(scene, settled, out, progress_every=5.0, launcher=None):
    """Write ``compaction.nc`` from a settled state file (``launcher``: as
    :func:`run_settle`)."""
    check_memory(scene)
    state, pid = datasets.open_state(settled, ("settle",))
    if scene.engine.name == "lammps":
        from ..lammps import runs as lammps_runs
        restart = datasets.restart_bytes(settled)
        return _on_lammps(
            scene, "compact", out, (pid,),
            lambda workdir, key: lammps_runs.compact(scene, state, progress_every, threads(),
                                                     restart, launcher, workdir, key),
            lambda r: _lammps_written(datasets.compaction_dataset(r[0]), r[1]))
    from ..engine import runs
    return _checkpointed(
        scene, "compact", out, (pid,),
        lambda ck: runs.compact(scene, state, progress_every, ck),
        lambda result: datasets.write(_threads_noted(datasets.compaction_dataset(result)), out,
                                      "compact", parameters(scene, "compact"), (pid,),
                                      title=f"{scene.name}: compaction by the moving wall",
                                      code=stage_code("compact")))


def run_trajectory(scene, out, duration, interval, initial=None, progress_every=5.0):
    """Write a trajectory file: the full state every ``interval`` (s) for ``duration`` (s)."""
    from ..engine import runs
    parents, particles = (), generate.particles(scene)      # (which checks the memory)
    if initial is not None:
        particles, pid = datasets.open_state(initial, ("generate", "settle", "compact"))
        parents = (pid,)
    frames, dt = guarded(scene, "trajectory", out, parents,
                         lambda: runs.trajectory(scene, particles, duration, interval,
                                                 progress_every))
    ds = datasets.trajectory_dataset(frames)
    ds["dt"] = ((), dt, {"units": "s", "long_name": "time step"})
    return datasets.write(_threads_noted(ds), out, "trajectory",
                          parameters(scene, "trajectory", duration=duration, interval=interval),
                          parents, title=f"{scene.name}: trajectory",
                          code=stage_code("trajectory"))
