"""Checkpoints of long stages: an engine snapshot and the stage's sampled series in one file,
written atomically, so that a killed run resumes and finishes with the same data, bit for
bit, as an uninterrupted one.

What a snapshot holds is the engine's business (:meth:`granular.engine.engine.Engine.snapshot`:
every field of its state groups); this module only stores it, under ``engine_<key>``, beside
the stage's series under ``stage_<key>`` and the ``key`` of the stage (the hash of its
parameters and parents), in ``<output>.checkpoint.npz`` beside the stage's output: outside
the rule's declared outputs, so Snakemake's clean-up of a killed job's output leaves it in
place. It is taken at sample boundaries, where the state is consistent, every
``checkpoint.interval`` seconds of simulated time; a stage that completes removes it.

The same format keeps a settling's end for a settling that continues it
(:func:`save_state`, :func:`load_state`): ``<settled.nc>.resume.npz``, keyed by that
dataset's id.
"""

import logging
import os

import numpy as np

from ..io.datasets import atomic_path

log = logging.getLogger("granular")


def save_state(path, key, snapshot, stage):
    """Write an engine ``snapshot`` and a stage's ``stage`` data (dicts of arrays) under
    ``key`` to ``path``, atomically."""
    blob = {f"engine_{k}": v for k, v in snapshot.items()}
    blob.update({f"stage_{k}": np.asarray(v) for k, v in stage.items()})
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, key=np.array(key), **blob)


def load_state(path, key):
    """``(snapshot, stage data)`` that :func:`save_state` wrote to ``path`` under ``key``;
    None (logged) when the file is missing, unreadable or of another key."""
    if not os.path.exists(path):
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        log.warning("%s unreadable (%s): starting afresh", path, exc)
        return None
    if str(data.pop("key", "")) != key:
        log.warning("%s belongs to other parameters: starting afresh", path)
        return None
    snap = {k[7:]: v for k, v in data.items() if k.startswith("engine_")}
    return snap, {k[6:]: v for k, v in data.items() if k.startswith("stage_")}


class Checkpoint:
    """Periodic checkpoints of one stage at ``path``; ``interval`` (s) None disables them."""

    def __init__(self, path, key, interval):
        self.path = os.fspath(path)
        self.key = key
        self.interval = interval
        self._next = interval

    def load(self):
        """``(snapshot, stage_data)`` of a matching checkpoint, else None."""
        saved = load_state(self.path, self.key)
        if saved is None:
            return None
        snap, stage = saved
        time = int(snap["step"]) * float(snap["dt"])
        log.info("resuming from checkpoint %s at t = %.4f s", self.path, time)
        if self.interval:
            self._next = (np.floor(time / self.interval) + 1) * self.interval
        return snap, stage

    def due(self, time, dt):
        """Whether a checkpoint is due at stage time ``time`` (s) of a run of step ``dt``."""
        return self.interval is not None and time >= self._next - 0.5 * dt

    def save(self, snapshot, stage, time):
        """Write ``snapshot`` and ``stage`` (dicts of arrays) atomically, taken at ``time`` (s)."""
        save_state(self.path, self.key, snapshot, stage)
        self._next += self.interval
        while self._next <= time:
            self._next += self.interval
        log.info("checkpoint at t = %.4f s: %s", time, self.path)

    def remove(self):
        if os.path.exists(self.path):
            os.remove(self.path)
