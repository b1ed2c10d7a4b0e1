"""The run's guard: the checks that stop a run gone wrong, the message that says why, and the
last good copy the engine goes back to.

:class:`Guard` is a base of :class:`granular.engine.engine.Engine` (which holds the set-up, the
running and the snapshots); its methods read the engine's state groups and counters. The
kernels check every step for non-finite values and excessive overlaps
(:func:`granular.engine.integrate.advance`); the energy balance is checked here at every
sample, with the contact springs' energy of :func:`granular.engine.contact.elastic_energy`.
The failure types are in :mod:`granular.engine.status`.

Units: SI (J, s, m).
"""

import numpy as np

from ..model.scene import defaults
from ..model.timestep import auto_dt, time_scales
from . import neighbours
from .contact import elastic_energy
from .integrate import kinetic_energy
from .status import Failure, InstabilityError, Status

GOOD = {"position": "pos", "velocity": "vel", "angular_velocity": "omega"}
"""The state dict's moving arrays and their fields of :class:`granular.engine.state.Particles`:
what the last good sample copies (its history is kept sparse beside them)."""


class Guard:
    """The guard of an engine's run and its last good sample.

    It stops a run with :class:`InstabilityError` on non-finite values, on an overlap
    above ``guard.max_overlap_fraction`` (both checked every step), or on an energy jump
    with no source (checked at every sample): the mechanical energy less the work of the
    moving walls, ``E - W`` (:meth:`energies`), rising above its running minimum by more
    than ``max_energy_jump`` times the largest kinetic + elastic energy seen so far
    (``max_energy_jump``: the argument, else the scene's ``guard.max_energy_jump``, 0.1 by
    default; ``inf``, or a scene value null, disables it). Gravity is inside E and the walls'
    work is subtracted, so only the integration can make ``E - W`` grow; damping and
    friction make it fall. The error carries the last good sample's full state (contacts
    included) and the :class:`Failure`, and the engine is rewound to that sample (its Gear
    derivatives are not: it is not meant to run on).

    The last good sample (``last_good``, a state dict) is the state at the last sample the
    guard passed, with its contact history kept sparse beside it (:meth:`_keep_good`).

    What it reads of the engine: the groups ``particles``, ``neighbours``, ``walls``, the
    constants ``law``, ``stepping``, ``scene``, the counters ``step``, ``ke``, and
    ``time``, ``dt``, ``state()``, ``full_state()``, ``_evaluate()`` and ``_rebuild()``.
    """

    def _start_guard(self, max_energy_jump):
        """The guard's settings (``max_energy_jump`` None: the scene's) and a first last good
        copy, of the current state."""
        if max_energy_jump is None:
            max_energy_jump = self.scene.guard.max_energy_jump
        self.max_energy_jump = np.inf if max_energy_jump is None else float(max_energy_jump)
        self.max_energy_growth = 0.0  # largest (E - W - running min) / energy scale so far
        self._energy = None           # guard bookkeeping, started by the first run()
        self.failure = None           # the guard's stop, if any (Failure)
        # the last good sample's copies, refilled at every sample (see _keep_good)
        self._good_arrays = {k: np.empty_like(self.particles.pos) for k in GOOD}
        self._good_pairs = (np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64),
                            np.empty((0, 3)))
        self._keep_good()

    def energies(self):
        """Energies (J) of the current state: ``kinetic`` (translation + rotation),
        ``elastic`` (stored in the contact springs,
        :func:`granular.engine.contact.elastic_energy`), ``potential`` (gravitational,
        ``-sum m g . x``), ``wall_work`` (done on the particles by the moving walls since the
        stage start) and ``balance`` = kinetic + elastic + potential - wall_work, which no
        source can raise: only damping, friction and the integration error change it."""
        p = self.particles
        el = elastic_energy(p, self.neighbours, self.walls, self.law)
        ke = kinetic_energy(p)
        pe = -float(p.mass @ (p.pos @ self.stepping.gravity))
        w = float(self.walls.work[0])
        return dict(kinetic=ke, elastic=el, potential=pe, wall_work=w,
                    balance=ke + el + pe - w)

    def _energy_start(self):
        e = self.energies()
        p = self.particles
        # round-off allowance: the potential is a sum of large terms of either sign
        roundoff = 1e-9 * float(np.abs(p.mass * (p.pos @ self.stepping.gravity)).sum())
        self._energy = dict(minimum=e["balance"], scale=e["kinetic"] + e["elastic"],
                            roundoff=roundoff)

    def _check_energy(self):
        if not np.isfinite(self.max_energy_jump):
            return
        e = self.energies()
        g = self._energy
        g["scale"] = max(g["scale"], e["kinetic"] + e["elastic"])
        rise = e["balance"] - g["minimum"]
        if not np.isfinite(rise):
            self._fail(Status.NONFINITE, 0.0, -1)
        if g["scale"] > 0.0:
            self.max_energy_growth = max(self.max_energy_growth, rise / g["scale"])
        if not self._within_allowance(rise, g["scale"], self.max_energy_jump):
            self._fail(Status.ENERGY, 0.0, -1, (rise, g["scale"], e["wall_work"]))
        g["minimum"] = min(g["minimum"], e["balance"])

    def _within_allowance(self, rise, scale, jump):
        """The energy guard's test: a rise (J) of the balance above its running minimum within
        ``jump`` times the energy scale (J) plus the round-off allowance."""
        return rise <= jump * scale + self._energy["roundoff"]

    def _keep_good(self):
        """Remember the current (checked) state, with the contact history, as the last good one.

        The history is kept sparse: only its nonzero entries (most list pairs and wall slots
        are not in contact, their history is zero), the pairs by their particles, not by
        their rows, so that the list need not be kept with them (after a rebuild that would
        be a third list in memory while the next is built). The copies are refilled in the
        same arrays from sample to sample (fresh ones would be faulted in page by page every
        time), so ``last_good`` holds until the next sample only."""
        self.last_good = self.state(copy_constants=False, into=self._good_arrays)
        nl = self.neighbours
        first, second, xi_pairs = self._good_pairs
        m = neighbours.history_pairs_into(nl.start, nl.j, nl.xi, first, second, xi_pairs)
        if m > first.shape[0]:
            # more contacts than ever before: larger arrays, the old ones dropped first
            self._good_pairs = self._good_history = first = second = xi_pairs = None
            cap = m + m // 8
            self._good_pairs = first, second, xi_pairs = (
                np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64),
                np.empty((cap, 3)))
            neighbours.history_pairs_into(nl.start, nl.j, nl.xi, first, second, xi_pairs)
        xi_wall = self.walls.xi.reshape(-1, 3)
        rows = neighbours.history_rows(xi_wall)
        self._good_history = (self.step, first[:m], second[:m], xi_pairs[:m], rows,
                              xi_wall[rows])

    def _rewind_to_last_good(self):
        """Put the engine back at its last good sample and return that state with its
        contacts (what a failed stage keeps in ``<out>.lastgood.nc``)."""
        good = self.last_good
        if "contact_first" in good:
            return good
        p, w = self.particles, self.walls
        self.step = int(good["step"])
        p.pos[:], p.vel[:], p.omega[:] = (good["position"], good["velocity"],
                                          good["angular_velocity"])
        w.offset[:] = w.offset0 + w.speed * self.time
        step, first, second, xi_pairs, rows, xi_walls = self._good_history
        self.neighbours.xi[:], w.xi[:] = 0.0, 0.0
        self._rebuild()                  # a list (and wall mask) of the good positions
        if step == self.step:
            # that list holds every pair with a history (in contact there, or a hair apart
            # after the corrector), and the forces do not depend on which list
            nl = self.neighbours
            neighbours.place_history(nl.start, nl.j, first, second, xi_pairs, nl.xi)
            self.walls.xi.reshape(-1, 3)[rows] = xi_walls
        # else the history went with a state set from outside (a resumed checkpoint)
        self._evaluate()
        self.ke = kinetic_energy(p)
        self.last_good = self.full_state()
        return self.last_good

    def _fail(self, status, worst, q, energy=None):
        """Stop the run: the :class:`Failure` of ``status`` (``worst``, the overlap ratio, and
        ``q``, the particle, as the kernels report them; ``energy``, ``(rise, scale,
        wall_work)`` in J, for an energy jump), the engine rewound to its last good sample,
        and :class:`InstabilityError` raised with what happened and its likely cause."""
        t, step = self.time, self.step
        p = self.particles
        if status == Status.NONFINITE:
            bad = ~np.isfinite(np.hstack([p.pos, p.vel, p.omega])).all(axis=1)
            q = int(np.argmax(bad)) if bad.any() else q
            cause = "non-finite position or velocity"
        elif status == Status.ENERGY:
            rise, scale, work = energy
            ke = 0.5 * (p.mass * (p.vel ** 2).sum(axis=1)
                        + p.inertia * (p.omega ** 2).sum(axis=1))
            q = int(np.argmax(ke))
            cause = (f"energy jump with no source: the mechanical energy (kinetic + elastic + "
                     f"gravitational) less the work of the moving walls ({work:.4g} J) rose "
                     f"{rise:.4g} J above its running minimum, {rise / scale:.3g} of the "
                     f"energy scale {scale:.4g} J (largest kinetic + elastic energy so far), "
                     f"above guard.max_energy_jump = {self.max_energy_jump:g}; the fastest "
                     f"particle is {q}, the largest overlap "
                     f"{self._largest_overlap():.3g} of the smaller radius")
        else:
            cause = (f"overlap {worst:.3g} of the smaller radius, above "
                     f"guard.max_overlap_fraction = {self.scene.guard.max_overlap_fraction:g}")
        self.failure = Failure(t, step, int(q), status)
        suggest = 0.5 * self.dt
        auto = None
        try:
            ts = time_scales(self.scene, self.last_good["position"], self.last_good["velocity"],
                             p.radius, p.mass)
            auto = auto_dt(self.scene, ts)
            suggest = min(suggest, auto)
            hint = (f"; dt: auto gives {auto:.3g} s, {ts.limited_by()}; the "
                    f"{self.scene.integrator.scheme} stability bound of the stiffest single "
                    f"contact is {ts.bound:.3g} s")
        except (ValueError, FloatingPointError, ZeroDivisionError):
            hint = ""
        if status == Status.OVERLAP and auto is not None and self.dt <= auto * (1.0 + 1e-9) \
                and self._energy_held():
            likely = (f"Likely cause: the particles are driven harder than the material "
                      f"allows: dt = {self.dt:.3g} s is at or below dt: auto ({auto:.3g} s) and "
                      f"the energy balance has not risen, so the integration resolves the "
                      f"contacts and a smaller dt will not help; a stiffer material, slower "
                      f"particles or a larger guard.max_overlap_fraction will.")
        else:
            likely = (f"Likely cause: the time step dt = {self.dt:.3g} s is too large for the "
                      f"contact stiffness or impact speed (try dt <= {suggest:.3g} s{hint}), "
                      f"or the particles are driven harder than the material allows.")
        good = self._rewind_to_last_good()
        raise InstabilityError(
            f"unstable run stopped at t = {t:.6g} s (step {step}): particle {q}: {cause}. "
            f"{likely} The last good state (t = {good['time']:.6g} s) is kept.", good,
            self.failure)

    def _energy_held(self):
        """True when the energy balance of the current state lies within the guard's allowance
        above its running minimum (no sign of a numerical blow-up)."""
        g = self._energy
        if g is None:
            return False
        e = self.energies()
        if not np.isfinite(e["balance"]):
            return False
        jump = self.max_energy_jump
        if not np.isfinite(jump):      # guard off: judge by the allowance it has by default
            jump = defaults().guard.max_energy_jump
        return self._within_allowance(e["balance"] - g["minimum"],
                                      max(g["scale"], e["kinetic"] + e["elastic"]), jump)

    def _largest_overlap(self):
        """Largest overlap / smaller radius of the current state."""
        with self._forces_kept():
            _, _, worst, _ = self._evaluate()
        return worst

    def _forces_kept(self):
        """A context in which a force evaluation leaves the engine's forces as they were."""
        return _Kept(self)


class _Kept:
    """Keeps an engine's forces, torques and wall forces across a block (an extra evaluation
    for output must not change what the next step starts from)."""

    def __init__(self, engine):
        self.engine = engine

    def __enter__(self):
        p, w = self.engine.particles, self.engine.walls
        self.saved = p.force.copy(), p.torque.copy(), w.force.copy()

    def __exit__(self, *exc):
        p, w = self.engine.particles, self.engine.walls
        p.force[:], p.torque[:], w.force[:] = self.saved
        return False
