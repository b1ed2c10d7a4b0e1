"""The paper's two stages in memory, gravity settling and wall compaction, and a sampled
trajectory of a hand-made scene (the file-to-file stages are :mod:`granular.pipeline.simulation`).

Units: SI (s, m, kg, N, J, Pa). Stage time starts at 0 in each stage. The compaction stage
adds or moves the wall ``compact.wall`` so that it touches the outermost particle, and drives
it at ``compact.velocity``.

A long stage may take a ``checkpoint``: any object with ``load()`` (``(snapshot, stage
data)`` of a matching earlier run, else None), ``due(time, dt)`` and ``save(snapshot, stage
data, time)``, such as :class:`granular.pipeline.checkpoint.Checkpoint`. The engine makes and
takes the snapshot (:meth:`granular.engine.engine.Engine.snapshot`); the stage adds its own
sampled series.
"""

import logging
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..analysis import stress
from ..model import generate
from ..model.scene import WALL_LABELS
from .engine import Engine
from .results import CompactResult, SettleResult, not_settled
from .status import SettleError
from .walls import WallSet

log = logging.getLogger("granular")


@dataclass
class Progress:
    """Reports a long run's progress (simulated time, steps/s, kinetic energy) to the
    ``granular`` logger every ``every`` wall-clock seconds."""
    stage: str
    n_particles: int
    t_goal: float = None
    every: float = 5.0
    _start: float = field(default_factory=_time.perf_counter)
    _last: float = 0.0

    def update(self, t, steps, ke, force=False):
        now = _time.perf_counter()
        if not force and now - self._last < self.every:
            return
        rate = steps / max(now - self._start, 1e-9)
        goal = f" of {self.t_goal:g}" if self.t_goal else ""
        log.info("%s: t = %.4f s%s, %d steps, %.0f steps/s (%.2f M particle-steps/s), "
                 "KE = %.4g J", self.stage, t, goal, steps, rate,
                 rate * self.n_particles / 1e6, ke)
        self._last = now


def _restored(scene, saved, what):
    """``(engine, stage data)`` from ``saved`` (``(snapshot, stage data)``), else None."""
    if saved is None:
        return None
    snap, stage = saved
    try:
        return Engine.restore(scene, snap), stage
    except KeyError as missing:      # a snapshot of another state layout
        log.warning("%s without %s: starting afresh", what, missing)
        return None


def _resume(scene, checkpoint):
    """``(engine, stage data)`` from a matching checkpoint, else None."""
    return _restored(scene, checkpoint.load() if checkpoint is not None else None, "checkpoint")


def _settle_series(times, kes, trans, snaps, n):
    """A settling's sampled series as its checkpoint (and its end, for a continuation) holds
    them: a dict of arrays."""
    req = sorted(snaps)
    return {"time": times, "ke": kes, "ke_trans": trans, "snap_req": np.array(req, float),
            "snap_time": np.array([snaps[t][0] for t in req], float),
            "snap_pos": np.array([snaps[t][1] for t in req], float).reshape(len(req), n, 3)}


def settle(scene, particles=None, progress_every=5.0, checkpoint=None, start=None, keep=False):
    """Stage 1: settle under gravity until the kinetic energy (``settle.energy``: total or
    translational) stays below ``settle.kinetic_energy_threshold`` for a trailing
    ``settle.window`` (s), and not before the last requested snapshot time.

    Judging over a window matters: a lightly damped frictionless packing keeps a slowly
    decaying bounce whose kinetic energy passes through near-zero twice a period.
    Raises :class:`granular.engine.status.SettleError` (with the last state) when
    ``settle.max_time`` passes first. With a ``checkpoint`` (module docstring) the run saves
    itself periodically and resumes from a matching checkpoint.

    ``start``: ``(snapshot, stage data)`` of the end of another settling of the same scene,
    whose rule this one's stops after (:meth:`granular.model.scene.Settle.stops_after`): the
    run continues that trajectory as from a checkpoint, and is the uninterrupted run's bit
    for bit. ``keep``: the result's ``end`` is that pair at this run's end, for such a
    continuation (else None).
    """
    s = scene.settle
    pending = sorted(s.snapshot_times)
    resumed = _resume(scene, checkpoint)
    if resumed is None and start is not None:
        resumed = _restored(scene, start, "the settling continued")
    if resumed is not None:
        eng, saved = resumed
        times, kes, trans = list(saved["time"]), list(saved["ke"]), list(saved["ke_trans"])
        snaps = {float(t): (float(at), p) for t, at, p in
                 zip(saved["snap_req"], saved["snap_time"], saved["snap_pos"])}
    else:
        particles = generate.particles(scene) if particles is None else particles
        eng = Engine(scene, particles, align=s.sample_interval)
        times, kes, trans = [0.0], [eng.ke], [_translational(eng)]
        snaps = {t: (0.0, eng.particles.pos.copy()) for t in pending if t <= 0.0}
    prog = Progress("settle", eng.n, s.max_time, progress_every)

    judged = trans if s.energy == "translational" else kes

    def on_sample(e):
        times.append(e.time)
        kes.append(e.ke)
        trans.append(_translational(e))
        for t in [t for t in pending if t not in snaps and e.time >= t - 0.5 * e.dt]:
            snaps[t] = (e.time, e.particles.pos.copy())
        done = s.done(e.time, e.dt, judged)
        if not done and checkpoint is not None and checkpoint.due(e.time, e.dt):
            checkpoint.save(e.snapshot(), _settle_series(times, kes, trans, snaps, e.n), e.time)
        return done

    # a continued run may be done where the other stopped: its uninterrupted run stops there
    if not (start is not None and s.done(eng.time, eng.dt, judged)):
        eng.run(0.0, s.sample_interval, on_sample, prog,
                end_step=int(round(s.max_time / eng.dt)))
    prog.update(eng.time, eng.step, eng.ke, force=True)
    if not s.settled(judged):
        raise SettleError(not_settled(s, judged), eng.full_state())
    end = (eng.snapshot(), _settle_series(times, kes, trans, snaps, eng.n)) if keep else None
    return SettleResult(eng.full_state(), np.array(times), np.array(kes), np.array(trans),
                        snaps, eng.dt, end)


def _translational(eng):
    """Translational kinetic energy (J) of the engine's particles."""
    p = eng.particles
    return 0.5 * float(np.dot(p.mass, np.einsum("ij,ij->i", p.vel, p.vel)))


def compact(scene, state, progress_every=5.0, checkpoint=None):
    """Stage 2: the wall ``compact.wall`` placed touching the outermost particle moves at
    ``compact.velocity`` for ``compact.duration``; wall reactions and Eq. 1 sampled every
    ``compact.sample_interval``. Checkpoints as in :func:`settle`."""
    c = scene.compact
    keys = ("time", "wall_force", "wall_position", "lower", "upper", "eq1", "ke")
    resumed = _resume(scene, checkpoint)
    if resumed is not None:
        eng, saved = resumed
        rows = {k: list(saved[k]) for k in keys}
    else:
        eng = Engine(scene, state, WallSet.of_state(state), align=c.sample_interval)
        eng.place_wall(c.wall, c.velocity)
        rows = {k: [] for k in keys}
    prog = Progress("compact", eng.n, c.duration, progress_every)

    def on_sample(e):
        full = e.full_state()
        lower, upper = stress.box_bounds(full)
        pos = np.full(len(WALL_LABELS), np.nan)
        pos[e.wallset.index] = e.walls_position_now()
        for k, v in (("time", e.time), ("wall_force", full["wall_force"]), ("wall_position", pos),
                     ("lower", lower), ("upper", upper),
                     ("eq1", stress.eq1(full, float(np.prod(upper - lower)))), ("ke", e.ke)):
            rows[k].append(v)
        if checkpoint is not None and checkpoint.due(e.time, e.dt):
            checkpoint.save(e.snapshot(), rows, e.time)

    if resumed is None:
        on_sample(eng)
    eng.run(0.0, c.sample_interval, on_sample, prog, end_step=int(round(c.duration / eng.dt)))
    prog.update(eng.time, eng.step, eng.ke, force=True)
    a = {k: np.array(v) for k, v in rows.items()}
    return CompactResult(eng.full_state(), a["time"], a["wall_force"], a["wall_position"],
                         a["lower"], a["upper"], a["eq1"], a["ke"],
                         float(eng.particles.mass.sum() * np.linalg.norm(eng.stepping.gravity)),
                         eng.dt)


def trajectory(scene, particles, duration, interval, progress_every=5.0):
    """Run a (hand-made) scene for ``duration`` (s), keeping the full state every
    ``interval`` (s), the first at t = 0. Returns ``(list of states, dt)``."""
    eng = Engine(scene, particles, align=interval)
    frames = [eng.full_state()]
    prog = Progress("trajectory", eng.n, duration, progress_every)
    eng.run(duration, interval, lambda e: frames.append(e.full_state()), prog)
    return frames, eng.dt
