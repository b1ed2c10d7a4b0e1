"""One LAMMPS run on every MPI rank: ``mpiexec -n K python -m granular.lammps.worker job.json``
(:func:`granular.lammps.runs.launch` writes the job and starts it).

The job (JSON) holds the deck's commands (:mod:`granular.lammps.deck`), the steps a sample,
the most steps, the dump arguments and, for a settle, the scene's settle section. Every rank
runs the same commands (LAMMPS splits the box among them); rank 0 writes into the job's
folder: ``series.json`` (time, kinetic energies and, when done, ``status``), the dumps of the
sampled steps (``atoms.<step>.dump``, ``pairs.<step>.dump``), the last good pair of dumps
(``good.*``), with a checkpoint a restart file and the series up to it (``ckpt.<step>.restart``,
``ckpt.json``; a job given ``resume`` goes on from them), the deck as run (``in.lammps``) and
LAMMPS' log. Progress goes to stderr, a line
every ``progress_every`` seconds.

Units: SI. A particle that moves more than its radius in a step stops the run (it is
unstable: a contact is crossed within one step); so does a kinetic energy that is not finite.
"""

import json
import math
import os
import sys
import time as _time

import numpy as np

from ..model.scene import Settle
from .deck import write_dump

# isort: off
from mpi4py import MPI          # before lammps: its wheel finds libmpi through mpi4py
import lammps
# isort: on


class Stop(Exception):
    """The run ends early, for the reason given."""


def _dump(lmp, job, folder, name):
    for kind, template in job["dumps"].items():
        lmp.command(write_dump(template, os.path.join(folder, name.replace("*", kind))))


def _runaway(lmp, comm, dt):
    """``(id, distance per step (m), radius (m))`` of the particle that moves farthest a
    step relative to its radius, over every rank."""
    nlocal = lmp.extract_global("nlocal")
    v = lmp.numpy.extract_atom("v")[:nlocal]
    r = lmp.numpy.extract_atom("radius")[:nlocal]
    ids = lmp.numpy.extract_atom("id")[:nlocal]
    ratio, who = 0.0, (0, 0.0, 0.0)
    if nlocal:
        step = np.sqrt((v * v).sum(axis=1)) * dt
        step = np.where(np.isfinite(step), step, np.inf)
        k = int(np.argmax(step / r))
        ratio, who = float(step[k] / r[k]), (int(ids[k]), float(step[k]), float(r[k]))
    best = comm.allreduce((ratio, who), op=MPI.MAX)
    return best


def run(job):
    comm = MPI.COMM_WORLD
    me = comm.Get_rank()
    folder = job["folder"]
    lmp = lammps.lammps(comm=comm, cmdargs=["-log", os.path.join(folder, "log.lammps"),
                                            "-screen", "none", "-nocite"])
    if me == 0:
        with open(os.path.join(folder, "in.lammps"), "w") as fh:
            fh.write("\n".join(job["deck"]) + "\n")
    dt, every, max_steps = job["dt"], job["steps_per_sample"], job["max_steps"]
    settle = Settle(**{**job["settle"], "snapshot_times": tuple(job["settle"]["snapshot_times"])}) \
        if job["mode"] == "settle" else None
    series = {"step": [], "time": [], "ke": [], "ke_trans": [], "snapshots": {},
              "version": lmp.version(), "ranks": comm.Get_size()}
    resume = job.get("resume")
    if resume is not None:                      # a checkpoint's series and step
        series.update({k: v for k, v in resume["series"].items()
                       if k not in ("version", "ranks")})
    start, last_note = _time.perf_counter(), 0.0
    good_every = max(1, int(round(job["good_interval"] / (every * dt))))

    def sample(step):
        t = step * dt
        ke_t = lmp.get_thermo("ke")
        ke = ke_t + lmp.extract_compute("erot", 0, 0)
        if not (math.isfinite(ke) and math.isfinite(ke_t)):
            raise Stop(f"the kinetic energy is {ke} at t = {t:.6g} s (step {step}): the run "
                       "blew up; likely cause: dt too large for the stiffest contact")
        ratio, (pid, dist, rad) = _runaway(lmp, comm, dt)
        if ratio > 1.0:
            raise Stop(f"at t = {t:.6g} s (step {step}) particle {pid - 1} moves {dist:.3g} m a "
                       f"step, more than its radius {rad:.3g} m: the run is unstable; likely "
                       f"cause: dt = {dt:.3g} s too large, or a contact far stiffer than the "
                       "scene's law")
        series["step"].append(step)
        series["time"].append(t)
        series["ke"].append(ke)
        series["ke_trans"].append(ke_t)
        if job["dump_every_sample"]:
            _dump(lmp, job, folder, f"*.{step}.dump")
        for ts in job["settle"]["snapshot_times"] if settle else ():
            if str(ts) not in series["snapshots"] and t >= ts - 0.5 * dt:
                series["snapshots"][str(ts)] = step
                _dump(lmp, job, folder, f"*.{step}.dump")
        if (len(series["step"]) - 1) % good_every == 0:
            _dump(lmp, job, folder, "good.*.dump")
            series["good_step"] = step
            if job["checkpoint"] and step > 0:
                checkpoint(step)

    def checkpoint(step):
        """A restart file of this step and the series up to it, the json written last (it
        names the restart), so that a kill leaves one whole checkpoint."""
        name = f"ckpt.{step}.restart"
        lmp.command(f"write_restart {os.path.join(folder, name)}")
        if me == 0:
            tmp = os.path.join(folder, "ckpt.json.tmp")
            with open(tmp, "w") as fh:
                json.dump({"step": step, "restart": name, "series": series}, fh)
            os.replace(tmp, os.path.join(folder, "ckpt.json"))
            for old in os.listdir(folder):
                if old.startswith("ckpt.") and old.endswith(".restart") and old != name:
                    os.remove(os.path.join(folder, old))

    def note(step, force=False):
        nonlocal last_note
        now = _time.perf_counter()
        if me == 0 and (force or now - last_note >= job["progress_every"]):
            rate = step / max(now - start, 1e-9)
            print(f"{job['mode']} (LAMMPS, {comm.Get_size()} ranks): t = {step * dt:.4f} s of "
                  f"{max_steps * dt:g}, {step} steps, {rate:.0f} steps/s "
                  f"({rate * job['n'] / 1e6:.2f} M particle-steps/s), KE = "
                  f"{series['ke'][-1]:.4g} J", file=sys.stderr, flush=True)
            last_note = now

    status, step = "done", resume["step"] if resume is not None else 0
    try:
        for c in job["deck"]:
            lmp.command(c)
        lmp.command("run 0 post no")
        if resume is None:
            sample(0)
        judged = series["ke_trans"] if settle and settle.energy == "translational" \
            else series["ke"]
        while step < max_steps:
            n = min(every, max_steps - step)
            lmp.command(f"run {n} pre no post no")
            step += n
            sample(step)
            note(step)
            if settle is not None and settle.done(step * dt, dt, judged):
                break
        else:
            if settle is not None and not settle.settled(judged):
                status = "unsettled"
        _dump(lmp, job, folder, "final.*.dump")
        series["final_step"] = step
        if job["mode"] == "settle":
            lmp.command(f"write_restart {os.path.join(folder, 'final.restart')}")
    except Stop as why:
        status = f"unstable: {why}"
    except Exception as exc:            # a LAMMPS error (the module raises it on every rank)
        status = f"LAMMPS error at t = {step * dt:.6g} s (step {step}): {exc}"
    if series["ke"]:
        note(step, force=True)
    series["status"] = status
    if me == 0:
        tmp = os.path.join(folder, "series.json.tmp")
        with open(tmp, "w") as fh:
            json.dump(series, fh)
        os.replace(tmp, os.path.join(folder, "series.json"))
    lmp.close()


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    with open(argv[0]) as fh:
        run(json.load(fh))


if __name__ == "__main__":
    main()
