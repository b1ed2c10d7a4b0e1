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
"""

import logging
import os

import numpy as np

from ..io.datasets import atomic_path

log = logging.getLogger("granular")


class Checkpoint:
    """Periodic checkpoints of one stage at ``path``; ``interval`` (s) None disables them."""

    def __init__(self, path, key, interval):
        self.path = os.fspath(path)
        self.key = key
        self.interval = interval
        self._next = interval

    def load(self):
        """``(snapshot, stage_data)`` of a matching checkpoint, else None."""
        if not os.path.exists(self.path):
            return None
        try:
            with np.load(self.path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (OSError, ValueError) as exc:
            log.warning("checkpoint %s unreadable (%s): starting afresh", self.path, exc)
            return None
        if str(data.pop("key", "")) != self.key:
            log.warning("checkpoint %s belongs to other parameters: starting afresh", self.path)
            return None
        snap = {k[7:]: v for k, v in data.items() if k.startswith("engine_")}
        stage = {k[6:]: v for k, v in data.items() if k.startswith("stage_")}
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
        blob = {f"engine_{k}": v for k, v in snapshot.items()}
        blob.update({f"stage_{k}": np.asarray(v) for k, v in stage.items()})
        with atomic_path(self.path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, key=np.array(self.key), **blob)
        self._next += self.interval
        while self._next <= time:
            self._next += self.interval
        log.info("checkpoint at t = %.4f s: %s", time, self.path)

    def remove(self):
        if os.path.exists(self.path):
            os.remove(self.path)
