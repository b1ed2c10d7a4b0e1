"""Checkpoints of long stages: the full engine state, written atomically, so that a killed run
resumes and finishes with the same data, bit for bit, as an uninterrupted one.

A checkpoint holds every array the stepping loop reads or carries (positions, velocities and
all Gear-5 derivatives, angular ones, the neighbour list with its reference positions, the
tangential displacements of pairs and walls, the walls' offsets and speeds, the last wall
forces), the step count, and the stage's own bookkeeping (sampled series so far). It is taken
at sample boundaries, where the state is consistent, every ``checkpoint.interval`` seconds of
simulated time, to ``<output>.checkpoint.npz`` beside the stage's output: outside the rule's
declared outputs, so Snakemake's clean-up of a killed job's output leaves it in place. Its
``key`` (the hash of the stage's parameters and parents) must match for a resume; a stage
that completes removes it.
"""

import logging
import os

import numpy as np

from .datasets import atomic_path

log = logging.getLogger("granular")

ENGINE_ARRAYS = ("pos", "vel", "acc", "d3", "d4", "d5", "omega", "alpha", "o3", "o4", "o5",
                 "radius", "mass", "nl_start", "nl_j", "xi_pair", "nl_ref", "xi_wall",
                 "w_offset0", "w_speed", "w_vel", "w_offset", "w_mask", "w_ref", "wall_force")
ENGINE_SCALARS = ("step", "dt", "ke", "max_overlap_seen", "n_rebuilds", "skin")


def engine_state(eng):
    """Everything needed to continue ``eng`` exactly (dict of arrays)."""
    d = {k: np.array(getattr(eng, k), copy=True) for k in ENGINE_ARRAYS}
    d.update({k: np.array(getattr(eng, k)) for k in ENGINE_SCALARS})
    d["wall_labels"] = np.array(eng.walls.labels, dtype="U5")
    return d


def restore_engine(scene, d):
    """An :class:`granular.simulate.Engine` continuing exactly from :func:`engine_state`."""
    from .simulate import Engine, Walls
    labels = [str(x) for x in d["wall_labels"]]
    sign = np.array([1.0 if lb.endswith("min") else -1.0 for lb in labels])
    particles = dict(position=d["pos"], velocity=d["vel"], angular_velocity=d["omega"],
                     radius=d["radius"], mass=d["mass"])
    eng = Engine(scene, particles, Walls(labels, sign * d["w_offset0"], d["w_vel"]),
                 dt=float(d["dt"]))
    for k in ENGINE_ARRAYS:
        if k in d:
            setattr(eng, k, np.ascontiguousarray(d[k]).copy())
    if "w_mask" not in d:       # a checkpoint from before wall masks
        eng._mask_walls()
    eng.step = int(d["step"])
    eng.ke = float(d["ke"])
    eng.max_overlap_seen = float(d["max_overlap_seen"])
    eng.n_rebuilds = int(d["n_rebuilds"])
    eng.skin = float(d["skin"])
    eng.last_good = eng.state()
    return eng


class Checkpoint:
    """Periodic checkpoints of one stage at ``path``; ``interval`` (s) None disables them."""

    def __init__(self, path, key, interval):
        self.path = os.fspath(path)
        self.key = key
        self.interval = interval
        self._next = interval

    def load(self):
        """``(engine_state, stage_data)`` of a matching checkpoint, else None."""
        if not os.path.exists(self.path):
            return None
        try:
            with np.load(self.path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (OSError, ValueError) as exc:
            log.warning("checkpoint %s unreadable (%s): starting afresh", self.path, exc)
            return None
        if str(data.pop("key")) != self.key:
            log.warning("checkpoint %s belongs to other parameters: starting afresh", self.path)
            return None
        eng = {k[7:]: v for k, v in data.items() if k.startswith("engine_")}
        stage = {k[6:]: v for k, v in data.items() if k.startswith("stage_")}
        log.info("resuming from checkpoint %s at t = %.4f s", self.path,
                 int(eng["step"]) * float(eng["dt"]))
        if self.interval:
            self._next = (np.floor(int(eng["step"]) * float(eng["dt"]) / self.interval) + 1) \
                * self.interval
        return eng, stage

    def due(self, eng):
        return self.interval is not None and eng.time >= self._next - 0.5 * eng.dt

    def save(self, eng, stage):
        """Write the engine and ``stage`` (dict of arrays) atomically."""
        blob = {f"engine_{k}": v for k, v in engine_state(eng).items()}
        blob.update({f"stage_{k}": np.asarray(v) for k, v in stage.items()})
        with atomic_path(self.path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, key=np.array(self.key), **blob)
        self._next += self.interval
        while self._next <= eng.time:
            self._next += self.interval
        log.info("checkpoint at t = %.4f s: %s", eng.time, self.path)

    def remove(self):
        if os.path.exists(self.path):
            os.remove(self.path)
