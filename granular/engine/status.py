"""How a stretch of steps ended: one enum, returned by the kernels and carried by a failed run.

The kernels (:func:`granular.engine.integrate.advance`) return DONE, OVERLAP or NONFINITE;
the engine adds ENERGY (its energy guard runs between kernel calls). A run the guard stops
raises :class:`granular.engine.engine.InstabilityError`, whose ``failure.status`` is one of
these: code that needs to know what happened reads it, never the message (which is for
people).
"""

from enum import IntEnum


class Status(IntEnum):
    DONE = 0          # the steps asked for (or up to a rebuild) were made
    OVERLAP = 2       # an overlap above guard.max_overlap_fraction of the smaller radius
    NONFINITE = 3     # a non-finite position, velocity or energy
    ENERGY = 4        # the energy balance rose with no source (granular.engine.engine)

    @property
    def label(self):
        """A short name for tables: 'overlap', 'non-finite', 'energy jump' ('none' for DONE)."""
        return {Status.DONE: "none", Status.OVERLAP: "overlap", Status.NONFINITE: "non-finite",
                Status.ENERGY: "energy jump"}[self]
