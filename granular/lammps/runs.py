"""Settle and compact in LAMMPS, on K MPI ranks: the lammps engine's two stages in memory, giving
the results :mod:`granular.engine.runs` gives (so that ``settled.nc`` and ``compaction.nc``
have the same variables, units and meaning, whichever engine made them).

Each run writes the scene as a deck (:mod:`granular.lammps.deck`) and a data file into a
temporary folder, starts ``python -m granular.lammps.worker`` there on K ranks (by the wheel's
``mpiexec``, or inside a SLURM allocation ``srun --mpi=pmi2``: :func:`launch`), and reads the
dumps back with the one reader (:mod:`granular.lammps.dumps`). Units: SI; stage time starts
at 0 in each stage, as the engine's.

A LAMMPS error, a rank that dies, an unstable run or one that does not settle raises the
engine's own :class:`~granular.engine.status.SimulationError` types, with the last good state
(the worker dumps one every ``checkpoint.interval``, or every second of simulated time) where
there is one. Given a ``workdir`` (the pipeline's ``<out>.lammps/``), the run works there and
checkpoints every ``checkpoint.interval`` (a LAMMPS restart file and the series up to it), and
a rerun with the same key resumes (:func:`run_folder`). LAMMPS' version, the deck as run and
the rank count go into the dataset's attributes (:func:`attributes`).
"""

import contextlib
import json
import logging
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass

import numpy as np

from ..engine.results import CompactResult, SettleResult, not_settled
from ..engine.status import InstabilityError, SettleError, SimulationError
from ..engine.walls import touching
from ..model.materials import pair_coefficients, wall_coefficients
from ..model.scene import WALL_LABELS
from ..model.timestep import align_dt, choose_dt
from . import deck as decks
from . import dumps, imports, version

log = logging.getLogger("granular")


def mpiexec():
    """The ``mpiexec`` of the MPI that mpi4py and LAMMPS use: the one beside this Python (the
    ``mpich`` wheel puts it there), else the first on the PATH."""
    here = os.path.join(os.path.dirname(sys.executable), "mpiexec")
    return here if os.path.exists(here) else shutil.which("mpiexec")


SLURM_LAUNCHER = "srun --mpi=pmi2"
"""How a job inside a SLURM allocation starts its ranks: the cluster's own launcher, with the
PMI-2 interface that the wheel's MPICH speaks (plain ``srun`` starts K single-rank copies).
The wheel's ``mpiexec`` works inside an allocation too (docs/lammps.md, "Under SLURM")."""


def launcher_command(launcher, ranks):
    """The command that starts ``ranks`` MPI ranks: ``launcher`` (a command line such as
    ``srun --mpi=pmi2`` or ``mpiexec``) with ``-n ranks``; None or ``auto`` chooses
    :data:`SLURM_LAUNCHER` inside a SLURM allocation, else the wheel's ``mpiexec``. One rank
    needs no launcher (MPI starts a singleton)."""
    if ranks == 1:
        return []
    if launcher in (None, "auto"):
        inside = "SLURM_JOB_ID" in os.environ and shutil.which("srun")
        launcher = SLURM_LAUNCHER if inside else "mpiexec"
    words = shlex.split(launcher)
    if words[0] == "mpiexec":
        exe = mpiexec()
        if exe is None:
            raise SimulationError("engine.name = lammps on several ranks needs mpiexec: pip "
                                  "install lammps mpich mpi4py")
        words[0] = exe
    return words + ["-n", str(ranks)]


def ranks_of(scene, threads=1):
    """The MPI ranks of a run: ``engine.ranks``, else the job's ``threads``."""
    return scene.engine.ranks or max(1, int(threads))


@dataclass
class Run:
    """A finished LAMMPS run: its folder's ``series`` (the worker's) and ``deck`` text."""
    folder: str
    series: dict
    deck: str
    restart: bytes = None     # LAMMPS' restart file of the end of a settle

    def frame(self, name):
        return (dumps.frames(os.path.join(self.folder, name.replace("*", "atoms")))[0],
                dumps.frames(os.path.join(self.folder, name.replace("*", "pairs")))[0])


def launch(job, ranks, folder, what, launcher=None):
    """Run ``job`` (a worker job) on ``ranks`` MPI ranks in ``folder``, started by
    ``launcher`` (:func:`launcher_command`); returns the worker's series. Raises
    :class:`SimulationError` when LAMMPS or a rank fails."""
    path = os.path.join(folder, "job.json")
    with open(path, "w") as fh:
        json.dump({**job, "folder": folder}, fh)
    series_path = os.path.join(folder, "series.json")
    if os.path.exists(series_path):           # an earlier attempt's, in a kept folder
        os.remove(series_path)
    cmd = launcher_command(launcher, ranks) + [sys.executable, "-m", "granular.lammps.worker",
                                               path]
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env = {**os.environ, "OMP_NUM_THREADS": "1",      # the worker imports this very package
           "PYTHONPATH": os.pathsep.join([root] + [p for p in [os.environ.get("PYTHONPATH")]
                                                   if p])}
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, env=env, cwd=folder)
    tail = []
    for line in proc.stderr:
        line = line.rstrip()
        tail = (tail + [line])[-20:]
        if line:
            log.info("%s", line)
    rc = proc.wait()
    if not os.path.exists(series_path):
        lammps_log = os.path.join(folder, "log.lammps")
        last = open(lammps_log).read().splitlines()[-15:] if os.path.exists(lammps_log) else []
        raise SimulationError(f"{what} on LAMMPS ({ranks} ranks) stopped with exit code {rc} "
                              "before it finished (a rank died, or MPI did not start):\n"
                              + "\n".join(tail + last))
    with open(series_path) as fh:
        return json.load(fh)


def _walls(state, moving=None):
    """``{label: position}`` of the run's walls at stage time ``t`` (a function of t)."""
    fixed = dict(zip(state["wall_labels"], state["wall_position"]))

    def at(t):
        out = dict(fixed)
        if moving is not None:
            out[moving[0]] = moving[1] + moving[2] * t
        return {lb: out[lb] for lb in WALL_LABELS if lb in out}
    return at


def law(scene):
    """The :class:`granular.lammps.dumps.Law` of ``scene`` (None when it has no friction)."""
    if not scene.frictional:
        return None
    pc = pair_coefficients(scene)
    wc = {lb: wall_coefficients(scene, lb) for lb in WALL_LABELS}
    return dumps.Law(pc.kt, pc.gamma_t, {lb: c.kt if c.mu > 0 else 0.0 for lb, c in wc.items()},
                     {lb: c.gamma_t for lb, c in wc.items()})


@contextlib.contextmanager
def run_folder(workdir, key):
    """The folder a run works in: ``workdir`` (kept for a later run to resume from; one of
    another ``key``, a stage's dataset id, is emptied first), or a temporary one when None.
    Yields ``(folder, checkpoint)``, the checkpoint's json (None without one)."""
    if workdir is None:
        with tempfile.TemporaryDirectory(prefix="granular-lammps-") as folder:
            yield folder, None
        return
    workdir = os.path.abspath(workdir)       # the ranks run in it, by absolute paths
    stamp = os.path.join(workdir, "key")
    if os.path.isdir(workdir) and (not os.path.exists(stamp) or
                                   open(stamp).read() != key):
        shutil.rmtree(workdir)
    os.makedirs(workdir, exist_ok=True)
    with open(stamp, "w") as fh:
        fh.write(key)
    ckpt = os.path.join(workdir, "ckpt.json")
    saved = None
    if os.path.exists(ckpt):
        with open(ckpt) as fh:
            saved = json.load(fh)
        if not os.path.exists(os.path.join(workdir, saved["restart"])):
            saved = None
    yield workdir, saved


def _run(scene, state, dt, mode, max_steps, interval, ranks, progress_every, moving=None,
         every_sample=False, restart=None, launcher=None, workdir=None, key=""):
    good = scene.checkpoint.interval or 1.0
    with run_folder(workdir, key) as (folder, saved):
        if saved is not None:
            log.info("%s on LAMMPS: resuming from checkpoint at t = %.4g s", mode,
                     saved["step"] * dt)
            d = decks.build(scene, state, dt, moving, restart=saved["restart"],
                            at=(saved["step"], saved["step"] * dt))
        else:
            d = decks.build(scene, state, dt, moving,
                            restart=None if restart is None else "in.restart")
        if restart is not None:
            with open(os.path.join(folder, "in.restart"), "wb") as fh:
                fh.write(restart)
        lower, upper = decks.box(state)
        with open(os.path.join(folder, "state.data"), "w") as fh:
            fh.write(decks.data_file(state, d.binning, lower, upper))
        s = scene.settle
        job = {"mode": mode, "deck": d.setup, "dt": dt, "n": len(state["radius"]),
               "steps_per_sample": max(1, int(round(interval / dt))), "max_steps": max_steps,
               "dumps": d.dumps,
               "dump_every_sample": every_sample, "good_interval": good,
               "progress_every": progress_every,
               "checkpoint": workdir is not None and scene.checkpoint.interval is not None,
               "resume": saved,
               "settle": {"kinetic_energy_threshold": s.kinetic_energy_threshold,
                          "window": s.window, "max_time": s.max_time,
                          "sample_interval": s.sample_interval,
                          "snapshot_times": list(s.snapshot_times), "energy": s.energy}}
        b = d.binning
        log.info("%s on LAMMPS %s, %d ranks: %d atom types, %d wall groups (largest stiffness "
                 "error %.2g between particles, %.2g against walls), dt = %.4g s", mode,
                 version(), ranks, b.n, b.groups, b.pair_error, b.wall_error, dt)
        series = launch(job, ranks, folder, mode, launcher)
        run = Run(folder, series, d.text)
        walls = _walls(state, moving)
        kt_law = law(scene)

        def read(name, step):
            a, p = run.frame(name)
            return dumps.state(a, p, walls(step * dt), kt_law, time=step * dt)

        status = series["status"]
        if status != "done":
            good_state = read("good.*.dump", series["good_step"]) if "good_step" in series \
                else None
            if status == "unsettled":
                raise SettleError(not_settled(s, series["ke_trans"] if s.energy ==
                                              "translational" else series["ke"]),
                                  read("final.*.dump", series["final_step"]))
            kind = InstabilityError if status.startswith("unstable") else SimulationError
            raise kind(f"{mode} on LAMMPS ({ranks} ranks): {status}", good_state)
        final = read("final.*.dump", series["final_step"])
        frames = [read(f"*.{k}.dump", k) for k in series["step"]] if every_sample else None
        snaps = {float(t): (k * dt, read(f"*.{k}.dump", k)["position"])
                 for t, k in series["snapshots"].items()}
        saved = os.path.join(folder, "final.restart")
        if os.path.exists(saved):
            with open(saved, "rb") as fh:
                run.restart = fh.read()
    return run, final, frames, snaps


def attributes(run):
    """The dataset attributes of a LAMMPS run: the engine, LAMMPS' version and the ranks MPI
    ran (the deck as run goes into the variable ``lammps_deck``: :attr:`Run.deck`)."""
    return {"engine": "lammps", "lammps_version": f"{version()} ({run.series['version']})",
            "lammps_ranks": int(run.series["ranks"])}


def _dt(scene, state, interval):
    dt, _ = choose_dt(scene, state["position"], state["velocity"], state["radius"],
                      state["mass"])
    return align_dt(dt, interval) if scene.integrator.dt == "auto" else dt


def settle(scene, particles, progress_every=5.0, threads=1, launcher=None, workdir=None,
           key=""):
    """Stage 1 in LAMMPS (:func:`granular.engine.runs.settle`'s rule and result): returns
    ``(SettleResult, Run)``; the :class:`Run` holds LAMMPS' restart file of the settled state
    (what a lammps compaction continues from). ``particles``: a state dict (``initial.nc``'s)."""
    s = scene.settle
    dt = _dt(scene, particles, s.sample_interval)
    run, final, _, snaps = _run(scene, particles, dt, "settle", int(round(s.max_time / dt)),
                                s.sample_interval, ranks_of(scene, threads), progress_every,
                                launcher=launcher, workdir=workdir, key=key)
    ser = run.series
    return SettleResult(final, np.array(ser["time"]), np.array(ser["ke"]),
                        np.array(ser["ke_trans"]), snaps, dt), run


def compact(scene, state, progress_every=5.0, threads=1, restart=None, launcher=None,
            workdir=None, key=""):
    """Stage 2 in LAMMPS (:func:`granular.engine.runs.compact`'s result): the wall
    ``compact.wall``, placed touching the outermost particle, moves at ``compact.velocity``;
    every sample's state is dumped and read. ``restart``: the settle's restart file (bytes),
    which carries the tangential histories; without it (a state another engine settled) the
    contacts start with none. Returns ``(CompactResult, Run)``."""
    c = scene.compact
    dt = _dt(scene, state, c.sample_interval)
    start = touching(c.wall, state["position"], state["radius"])
    moving = (c.wall, float(start), float(c.velocity))
    state = {**state, "wall_labels": [lb for lb in state["wall_labels"] if lb != c.wall],
             "wall_position": np.array([p for lb, p in zip(state["wall_labels"],
                                                          state["wall_position"])
                                        if lb != c.wall])}
    run, final, frames, _ = _run(scene, state, dt, "compact", int(round(c.duration / dt)),
                                 c.sample_interval, ranks_of(scene, threads), progress_every,
                                 moving, every_sample=True, restart=restart,
                                 launcher=launcher, workdir=workdir, key=key)
    a = imports.compaction_rows(frames)
    ser = run.series
    weight = float(state["mass"].sum() * np.linalg.norm(scene.gravity))
    final["wall_velocity"] = np.array([np.eye(3)["xyz".index(lb[0])] * c.velocity
                                       if lb == c.wall else np.zeros(3)
                                       for lb in final["wall_labels"]])
    return CompactResult(final, np.array(ser["time"]), a["wall_force"], a["wall_position"],
                         a["lower"], a["upper"], a["eq1"], a["ke"], weight,
                         dt), run
