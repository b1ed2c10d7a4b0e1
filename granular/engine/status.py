"""How a run ended: the :class:`Status` the kernels return, and the failure types a stopped run
raises.

The kernels (:func:`granular.engine.integrate.advance`) return DONE, OVERLAP or NONFINITE;
the engine adds ENERGY (its energy guard runs between kernel calls, :mod:`granular.engine.guard`).
A run the guard stops raises :class:`InstabilityError`, whose ``failure`` (a :class:`Failure`)
says when, where and which ``status``: code that needs to know what happened reads it, never
the message (which is for people). Settling that does not settle raises :class:`SettleError`
(:mod:`granular.engine.runs`); both are :class:`SimulationError`. (They are importable from
:mod:`granular.engine.engine` too.)
"""

from dataclasses import dataclass
from enum import IntEnum


class Status(IntEnum):
    DONE = 0          # the steps asked for (or up to a rebuild) were made
    OVERLAP = 2       # an overlap above guard.max_overlap_fraction of the smaller radius
    NONFINITE = 3     # a non-finite position, velocity or energy
    ENERGY = 4        # the energy balance rose with no source (granular.engine.guard)

    @property
    def label(self):
        """A short name for tables: 'overlap', 'non-finite', 'energy jump' ('none' for DONE)."""
        return {Status.DONE: "none", Status.OVERLAP: "overlap", Status.NONFINITE: "non-finite",
                Status.ENERGY: "energy jump"}[self]


@dataclass(frozen=True)
class Failure:
    """Why and where the guard stopped a run: stage time (s), step, particle and status."""
    time: float
    step: int
    particle: int
    status: Status


class SimulationError(RuntimeError):
    """A run that cannot go on; ``last_good`` is the state dict of the last good sample."""

    def __init__(self, message, last_good=None, failure=None):
        super().__init__(message)
        self.last_good = last_good
        self.failure = failure


class InstabilityError(SimulationError):
    """The guard stopped a run (non-finite values, an excessive overlap or an energy jump);
    ``failure`` says which (:class:`Failure`)."""


class SettleError(SimulationError):
    """Settling did not reach the kinetic-energy threshold within ``settle.max_time``."""
