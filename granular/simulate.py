"""The simulation engine and the paper's two stages: gravity settling and wall compaction.

Units: SI (s, m, kg, N, J). Stage time starts at 0 in each stage; the state carried from one
stage to the next is positions, velocities, angular velocities and the tangential
displacements of the contacts; integrator derivatives are re-initialised from the forces at
each stage start (``acc`` from the first force evaluation, higher ones zero), so a stage run
from a file behaves exactly like one run straight after its predecessor.

Walls are the box planes a scene lists (``box.walls``); see :mod:`granular.contact` for their
normals and sign conventions. The compaction stage adds or moves the wall ``compact.wall`` so
that it touches the outermost particle, and drives it at ``compact.velocity``.
"""

import logging
import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from . import allocator, generate, neighbours, parallel, stress
from .contact import count_contacts
from .integrate import (DONE, NONFINITE, OVERLAP, REBUILD, SCHEMES, advance, elastic_energy,
                        evaluate, kinetic_energy, rebuild_list)
from .scene import WALL_LABELS, defaults
from .timestep import auto_dt, choose_dt, law_coefficients, time_scales

log = logging.getLogger("granular")

_AXIS = {"x": 0, "y": 1, "z": 2}
_DEFAULT_SKIN = 0.3   # of the largest radius: fewer rebuilds while particles fall fast
SKIN_GROWTH = 3.0     # the widest skin, over the narrowest (neighbours.adaptive_skin)

ENERGY = 4            # guard status of an energy jump (checked here at samples, not in advance)


class SimulationError(RuntimeError):
    """A run that cannot go on; ``last_good`` is the state dict of the last good sample."""

    def __init__(self, message, last_good=None):
        super().__init__(message)
        self.last_good = last_good


class InstabilityError(SimulationError):
    """The guard stopped a run (non-finite values, an excessive overlap or an energy jump)."""


class SettleError(SimulationError):
    """Settling did not reach the kinetic-energy threshold within ``settle.max_time``."""


def wall_normal(label):
    """Inward unit normal of a box wall label, e.g. ``z_min`` -> (0, 0, 1)."""
    n = np.zeros(3)
    n[_AXIS[label[0]]] = 1.0 if label.endswith("min") else -1.0
    return n


@dataclass
class Walls:
    """The walls of a run: labels, inward normals, plane offsets (``n . x = offset``) and
    velocities (m/s). ``position`` is the wall's coordinate along its axis (m)."""
    labels: list
    position: np.ndarray
    velocity: np.ndarray = None

    def __post_init__(self):
        self.position = np.asarray(self.position, dtype=float).copy()
        n = len(self.labels)
        self.velocity = (np.zeros((n, 3)) if self.velocity is None
                         else np.asarray(self.velocity, dtype=float).reshape(n, 3).copy())
        self.normal = np.array([wall_normal(lb) for lb in self.labels]).reshape(n, 3)
        self.index = np.array([WALL_LABELS.index(lb) for lb in self.labels], dtype=np.int64)

    @property
    def offset(self):
        sign = np.array([1.0 if lb.endswith("min") else -1.0 for lb in self.labels])
        return sign * self.position

    @property
    def speed(self):
        """Rate of change of each offset (m/s): ``n . v``."""
        return np.einsum("wi,wi->w", self.normal, self.velocity) if len(self.labels) else np.zeros(0)

    @classmethod
    def of_scene(cls, scene):
        labels = list(scene.box.walls)
        return cls(labels, [scene.box.bound(lb) for lb in labels])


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
    _steps0: int = 0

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


class Engine:
    """A DEM run over one scene: particles, walls, neighbour list and integrator state.

    ``particles`` is a dict as made by :func:`granular.generate.particles` and may carry
    ``contact_first``, ``contact_second``, ``tangential_displacement`` (the contacts of a
    saved state, walls as ``-1-wall_index``) whose history is restored.

    ``dt`` None takes the scene's (:func:`granular.timestep.choose_dt`); with ``align`` (s)
    an ``auto`` step is shortened to the next whole fraction of that interval.

    The guard stops a run with :class:`InstabilityError` on non-finite values, on an overlap
    above ``guard.max_overlap_fraction`` (both checked every step), or on an energy jump
    with no source (checked at every sample): the mechanical energy less the work of the
    moving walls, ``E - W`` (:meth:`energies`), rising above its running minimum by more
    than ``max_energy_jump`` times the largest kinetic + elastic energy seen so far
    (``max_energy_jump``: the argument, else the scene's ``guard.max_energy_jump``, 0.1 by
    default; ``inf``, or a scene value null, disables it). Gravity
    is inside E and the walls' work is subtracted, so only the integration can make
    ``E - W`` grow; damping and friction make it fall. The error carries the last good
    sample's full state (contacts included), and the engine is rewound to it (its Gear
    derivatives are not: it is not meant to run on).
    """

    def __init__(self, scene, particles, walls=None, dt=None, max_energy_jump=None,
                 align=None):
        allocator.keep_large_arrays_mapped()    # rebuilds' freed lists leave the resident set
        self.scene = scene
        self.walls = walls if walls is not None else Walls.of_scene(scene)
        c = lambda a: np.ascontiguousarray(a, dtype=float)   # noqa: E731
        self.pos = c(particles["position"]).copy()
        self.vel = c(particles["velocity"]).copy()
        self.omega = c(particles["angular_velocity"]).copy()
        self.radius = c(particles["radius"]).copy()
        self.mass = c(particles["mass"]).copy()
        n = len(self.radius)
        self.n = n
        self.inv_mass = 1.0 / self.mass
        self.inertia = 0.4 * self.mass * self.radius ** 2
        self.inv_inertia = 1.0 / self.inertia
        self.gravity = np.array(scene.gravity, dtype=float)
        self.frictional = bool(scene.frictional)
        self.scheme = SCHEMES[scene.integrator.scheme]
        self.kn_coef, self.kt_coef = law_coefficients(scene.material)
        self.hertz = scene.contact.alpha == 1.5
        if dt is None:
            dt, self.time_scales = choose_dt(scene, self.pos, self.vel, self.radius, self.mass)
            if align is not None and scene.integrator.dt == "auto":
                # a whole number of steps per sample: samples, snapshots and the end of a
                # stage fall on their nominal times (the step only gets smaller)
                dt = align / math.ceil(align / dt * (1.0 - 1e-12))
        self.dt = float(dt)
        # the list's skin (m) grows while particles move fast (neighbours.adaptive_skin)
        self.skin_min = (scene.integrator.skin if scene.integrator.skin is not None
                         else _DEFAULT_SKIN * float(self.radius.max()))
        self.skin_max = SKIN_GROWTH * self.skin_min
        self.skin = self.skin_min
        self.step = 0
        self.ke = kinetic_energy(self.vel, self.omega, self.mass, self.inertia)
        self.n_rebuilds = 0
        self.max_overlap_seen = 0.0   # largest overlap / smaller radius met so far
        if max_energy_jump is None:
            max_energy_jump = scene.guard.max_energy_jump
        self.max_energy_jump = np.inf if max_energy_jump is None else float(max_energy_jump)
        self.wall_work = np.zeros(1)  # J done by the moving walls on the particles this stage
        self.max_energy_growth = 0.0  # largest (E - W - running min) / energy scale so far
        self._energy = None           # guard bookkeeping, started by the first run()
        self.failure = None           # time, step and status of the guard's stop, if any
        self.threads = parallel.threads()  # kernel threads of the last run() (granular.parallel)
        z = lambda: np.zeros((n, 3))   # noqa: E731
        self.acc, self.d3, self.d4, self.d5 = z(), z(), z(), z()
        self.alpha, self.o3, self.o4, self.o5 = z(), z(), z(), z()
        self.force, self.torque = z(), z()
        self.nl_start, self.nl_j = np.zeros(n + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
        self.xi_pair = np.zeros((0, 3))
        self._set_walls(self.walls)
        self.nl_ref = np.empty_like(self.pos)     # where the list was built, set by _rebuild
        self._rebuild()
        if "contact_first" in particles:
            self._restore_history(particles)
        self._initial_forces()
        # the last good sample's copies, refilled at every sample (see _keep_good)
        self._good_arrays = dict(position=np.empty_like(self.pos),
                                 velocity=np.empty_like(self.vel),
                                 angular_velocity=np.empty_like(self.omega))
        self._good_pairs = (np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64),
                            np.empty((0, 3)))
        self._keep_good()

    # -- set-up ------------------------------------------------------------------------
    def _set_walls(self, walls):
        self.walls = walls
        nw = len(walls.labels)
        self.w_normal = np.ascontiguousarray(walls.normal)
        self.w_offset0 = np.ascontiguousarray(walls.offset)
        self.w_offset = self.w_offset0.copy()
        self.w_speed = np.ascontiguousarray(walls.speed)
        self.w_vel = np.ascontiguousarray(walls.velocity)
        self.wall_force = np.zeros((nw, 3))
        old = getattr(self, "xi_wall", None)
        self.xi_wall = np.zeros((self.n if self.frictional else 0, nw, 3))
        if old is not None and old.size and self.frictional:
            for w, lb in enumerate(walls.labels):
                if lb in self._wall_labels_of_xi:
                    self.xi_wall[:, w] = old[:, self._wall_labels_of_xi.index(lb)]
        self._wall_labels_of_xi = list(walls.labels)
        if hasattr(self, "nl_ref"):       # walls changed under a list: mask them again
            self._mask_walls()

    def _rebuild(self):
        self.skin = neighbours.adaptive_skin(self.vel, self.dt, self.skin_min, self.skin_max)
        self.nl_start, self.nl_j, self.xi_pair = rebuild_list(
            self.pos, self.radius, self.skin, self.frictional, self.nl_start, self.nl_j,
            self.xi_pair, self.nl_ref, self.threads)
        self.n_rebuilds += 1
        self._mask_walls()

    def _mask_walls(self):
        """The walls each particle may touch while the list holds, from the list's reference
        positions and the walls where they are now (:func:`granular.neighbours.wall_mask`)."""
        self.w_ref = self.w_offset.copy()
        self.w_mask = np.zeros(self.n, dtype=np.int64)
        neighbours.wall_mask(self.w_mask, self.nl_ref, self.radius, self.w_normal, self.w_ref,
                             self.skin, self.xi_wall)

    def _restore_history(self, particles):
        if not self.frictional:
            return
        first = np.asarray(particles["contact_first"], dtype=np.int64)
        second = np.asarray(particles["contact_second"], dtype=np.int64)
        xi = np.asarray(particles["tangential_displacement"], dtype=float)
        pair = second >= 0
        # xi is stored for the (first, second) orientation; place_history turns it for i < j
        neighbours.place_history(self.nl_start, self.nl_j, first[pair], second[pair],
                                 np.ascontiguousarray(xi[pair]), self.xi_pair)
        for a, b, x in zip(first[~pair], second[~pair], xi[~pair]):
            label = WALL_LABELS[-1 - b]
            if label in self.walls.labels:
                self.xi_wall[a, self.walls.labels.index(label)] = x

    def _initial_forces(self):
        """Forces at the current state without advancing history: a (and the angular one)
        from them, Gear's higher derivatives zero."""
        self._evaluate()
        self.acc[:] = self.force * self.inv_mass[:, None] + self.gravity
        if self.frictional:
            self.alpha[:] = self.torque * self.inv_inertia[:, None]
        for a in (self.d3, self.d4, self.d5, self.o3, self.o4, self.o5):
            a[:] = 0.0

    def _evaluate(self, record=False):
        n_cap = (count_contacts(self.pos, self.radius, self.nl_start, self.nl_j, self.w_normal,
                                self.w_offset) if record else 0)   # records sized exactly
        rec = (np.zeros(n_cap, dtype=np.int64), np.zeros(n_cap, dtype=np.int64),
               np.zeros((n_cap, 3)), np.zeros((n_cap, 3)), np.zeros((n_cap, 3)))
        n_rec, worst, p = evaluate(
            self.frictional, self.pos, self.vel, self.omega, self.radius, self.mass,
            self.nl_start, self.nl_j, self.xi_pair, self.w_normal, self.w_offset, self.w_vel,
            self.w_mask, self.xi_wall, self.kn_coef, self.kt_coef, self.hertz,
            self.scene.contact.damping_normal, self.scene.contact.damping_tangential,
            self.scene.contact.friction, 0.0, False,
            self.force, self.torque, self.wall_force, *rec)
        if n_rec != n_cap:      # count_contacts tests every pair of the list and every wall
            raise RuntimeError(f"internal error at t = {self.time:.6g} s: the kernels found "
                               f"{n_rec} of the {n_cap} contacts in touch (the wall mask left "
                               f"some out)")
        return rec, n_rec, worst, p

    # -- walls ---------------------------------------------------------------------------
    def place_wall(self, label, velocity_along_axis):
        """Add (or move) wall ``label`` so that it touches the outermost particle, moving at
        ``velocity_along_axis`` (m/s, signed along its axis); stage time restarts at 0."""
        ax = _AXIS[label[0]]
        top = label.endswith("max")
        x = self.pos[:, ax]
        touch = (x + self.radius).max() if top else (x - self.radius).min()
        # the overlap the kernels compute, R - |x - wall|, must not come out a rounding error
        # above zero: at h > 0 the dashpot would already push with gamma m v_n
        away = np.inf if top else -np.inf
        while (self.radius - ((touch - x) if top else (x - touch))).max() > 0.0:
            touch = np.nextafter(touch, away)
        labels = list(self.walls.labels)
        position = list(self.walls_position_now())
        velocity = list(self.walls.velocity)
        v = np.zeros(3)
        v[ax] = velocity_along_axis
        if label in labels:
            k = labels.index(label)
            position[k], velocity[k] = touch, v
        else:
            labels.append(label)
            position.append(touch)
            velocity.append(v)
        self._set_walls(Walls(labels, position, velocity))
        self.step = 0
        self._initial_forces()
        self._keep_good()
        self.wall_work[0] = 0.0
        self._energy = None

    def walls_position_now(self):
        sign = np.array([1.0 if lb.endswith("min") else -1.0 for lb in self.walls.labels])
        return sign * self.w_offset

    # -- running ---------------------------------------------------------------------------
    @property
    def time(self):
        return self.step * self.dt

    def run(self, duration, sample_interval, on_sample=None, progress=None, end_step=None):
        """Advance by ``duration`` (s) (or up to step ``end_step`` of the stage), calling
        ``on_sample(engine)`` every ``sample_interval`` (s) of stage time; a True return
        stops the run there.

        Sample instants are whole numbers of steps from the stage start, so sampling does
        not change the trajectory, and a run resumed at a sample continues exactly.
        Raises :class:`InstabilityError` if the guard trips.
        """
        every = max(1, int(round(sample_interval / self.dt)))
        end = self.step + int(round(duration / self.dt)) if end_step is None else end_step
        c = self.scene.contact
        if self._energy is None:
            self._energy_start()
        self.threads = parallel.threads()   # 1: serial kernels (granular.parallel)
        while self.step < end:
            target = min(end, (self.step // every + 1) * every)
            while self.step < target:
                (done, status, worst, p, ke, self.nl_start, self.nl_j, self.xi_pair,
                 self.nl_ref, rebuilt, self.skin) = advance(
                    target - self.step, self.scheme, self.frictional, self.dt, self.step,
                    self.pos, self.vel, self.acc, self.d3, self.d4, self.d5,
                    self.omega, self.alpha, self.o3, self.o4, self.o5,
                    self.radius, self.mass, self.inv_mass, self.inertia, self.inv_inertia,
                    self.gravity, self.nl_start, self.nl_j, self.xi_pair, self.nl_ref,
                    self.skin, self.skin_min, self.skin_max,
                    self.w_normal, self.w_offset0, self.w_speed, self.w_vel,
                    self.w_offset, self.w_mask, self.w_ref, self.xi_wall, self.wall_force,
                    self.kn_coef, self.kt_coef, self.hertz, c.damping_normal,
                    c.damping_tangential, c.friction, self.scene.guard.max_overlap_fraction,
                    self.force, self.torque, self.wall_work, self.threads)
                self.step += done
                self.ke = ke
                self.max_overlap_seen = max(self.max_overlap_seen, worst)
                self.n_rebuilds += rebuilt      # advance rebuilds the list when it must
                if status == REBUILD:
                    self._rebuild()
                elif status in (OVERLAP, NONFINITE):
                    self._fail(status, worst, p)
            self._check_energy()
            self._keep_good()
            if progress is not None:
                progress.update(self.time, self.step, self.ke)
            if on_sample is not None and on_sample(self):
                return

    # -- the guard -------------------------------------------------------------------------
    def energies(self):
        """Energies (J) of the current state: ``kinetic`` (translation + rotation),
        ``elastic`` (stored in the contact springs, :func:`granular.integrate.elastic_energy`),
        ``potential`` (gravitational, ``-sum m g . x``), ``wall_work`` (done on the particles
        by the moving walls since the stage start) and ``balance`` = kinetic + elastic +
        potential - wall_work, which no source can raise: only damping, friction and the
        integration error change it."""
        el = elastic_energy(self.frictional, self.pos, self.radius, self.nl_start, self.nl_j,
                            self.xi_pair, self.w_normal, self.w_offset, self.xi_wall,
                            self.kn_coef, self.kt_coef, self.hertz)
        ke = kinetic_energy(self.vel, self.omega, self.mass, self.inertia)
        pe = -float(self.mass @ (self.pos @ self.gravity))
        w = float(self.wall_work[0])
        return dict(kinetic=ke, elastic=el, potential=pe, wall_work=w,
                    balance=ke + el + pe - w)

    def _energy_start(self):
        e = self.energies()
        # round-off allowance: the potential is a sum of large terms of either sign
        roundoff = 1e-9 * float(np.abs(self.mass * (self.pos @ self.gravity)).sum())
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
            self._fail(NONFINITE, 0.0, -1)
        if g["scale"] > 0.0:
            self.max_energy_growth = max(self.max_energy_growth, rise / g["scale"])
        if not self._within_allowance(rise, g["scale"], self.max_energy_jump):
            self._fail(ENERGY, 0.0, -1, (rise, g["scale"], e["wall_work"]))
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
        be a third list in memory while the next is built)."""
        # The copies are kept in the same arrays from sample to sample (fresh ones would be
        # faulted in page by page every time: 0.28 us a particle at N = 506 880, against 0.05
        # refilling these); so ``last_good`` holds until the next sample only.
        self.last_good = self.state(copy_constants=False, into=self._good_arrays)
        first, second, xi_pairs = self._good_pairs
        m = neighbours.history_pairs_into(self.nl_start, self.nl_j, self.xi_pair, first,
                                          second, xi_pairs)
        if m > first.shape[0]:
            # more contacts than ever before: larger arrays, the old ones dropped first
            self._good_pairs = self._good_history = first = second = xi_pairs = None
            cap = m + m // 8
            self._good_pairs = first, second, xi_pairs = (
                np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64),
                np.empty((cap, 3)))
            neighbours.history_pairs_into(self.nl_start, self.nl_j, self.xi_pair, first,
                                          second, xi_pairs)
        xi_wall = self.xi_wall.reshape(-1, 3)
        walls = neighbours.history_rows(xi_wall)
        self._good_history = (self.step, first[:m], second[:m], xi_pairs[:m], walls,
                              xi_wall[walls])

    def _rewind_to_last_good(self):
        """Put the engine back at its last good sample and return that state with its
        contacts (what a failed stage keeps in ``<out>.lastgood.nc``)."""
        good = self.last_good
        if "contact_first" in good:
            return good
        self.step = int(good["step"])
        self.pos[:], self.vel[:], self.omega[:] = (good["position"], good["velocity"],
                                                   good["angular_velocity"])
        self.w_offset[:] = self.w_offset0 + self.w_speed * self.time
        step, first, second, xi_pairs, walls, xi_walls = self._good_history
        self.xi_pair[:], self.xi_wall[:] = 0.0, 0.0
        self._rebuild()                  # a list (and wall mask) of the good positions
        if step == self.step:
            # that list holds every pair with a history (in contact there, or a hair apart
            # after the corrector), and the forces do not depend on which list
            neighbours.place_history(self.nl_start, self.nl_j, first, second, xi_pairs,
                                     self.xi_pair)
            self.xi_wall.reshape(-1, 3)[walls] = xi_walls
        # else the history went with a state set from outside (a resumed checkpoint)
        self._evaluate()
        self.ke = kinetic_energy(self.vel, self.omega, self.mass, self.inertia)
        self.last_good = self.full_state()
        return self.last_good

    def _fail(self, status, worst, p, energy=None):
        t, step = self.time, self.step
        self.failure = dict(time=t, step=step, status=status)
        if status == NONFINITE:
            bad = ~np.isfinite(np.hstack([self.pos, self.vel, self.omega])).all(axis=1)
            p = int(np.argmax(bad)) if bad.any() else p
            cause = "non-finite position or velocity"
        elif status == ENERGY:
            rise, scale, work = energy
            ke = 0.5 * (self.mass * (self.vel ** 2).sum(axis=1)
                        + self.inertia * (self.omega ** 2).sum(axis=1))
            p = int(np.argmax(ke))
            cause = (f"energy jump with no source: the mechanical energy (kinetic + elastic + "
                     f"gravitational) less the work of the moving walls ({work:.4g} J) rose "
                     f"{rise:.4g} J above its running minimum, {rise / scale:.3g} of the "
                     f"energy scale {scale:.4g} J (largest kinetic + elastic energy so far), "
                     f"above guard.max_energy_jump = {self.max_energy_jump:g}; the fastest "
                     f"particle is {p}, the largest overlap "
                     f"{self._largest_overlap():.3g} of the smaller radius")
        else:
            cause = (f"overlap {worst:.3g} of the smaller radius, above "
                     f"guard.max_overlap_fraction = {self.scene.guard.max_overlap_fraction:g}")
        suggest = 0.5 * self.dt
        auto = None
        try:
            ts = time_scales(self.scene, self.last_good["position"], self.last_good["velocity"],
                             self.radius, self.mass)
            auto = auto_dt(self.scene, ts)
            suggest = min(suggest, auto)
            hint = (f"; dt: auto gives {auto:.3g} s, the {self.scene.integrator.scheme} "
                    f"stability bound of the stiffest single contact is {ts.bound:.3g} s")
        except (ValueError, FloatingPointError, ZeroDivisionError):
            hint = ""
        if status == OVERLAP and auto is not None and self.dt <= auto * (1.0 + 1e-9) \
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
            f"unstable run stopped at t = {t:.6g} s (step {step}): particle {p}: {cause}. "
            f"{likely} The last good state (t = {good['time']:.6g} s) is kept.", good)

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
        force, torque, wall_force = self.force.copy(), self.torque.copy(), self.wall_force.copy()
        _, _, worst, _ = self._evaluate()
        self.force[:], self.torque[:], self.wall_force[:] = force, torque, wall_force
        return worst

    # -- output ----------------------------------------------------------------------------
    def contacts(self):
        """The contacts of the current state: dict of ``contact_first``, ``contact_second``
        (wall as ``-1-wall_index`` of the six labels), ``contact_force`` (on first, N),
        ``contact_point`` (m), ``tangential_displacement`` (m). Leaves the state unchanged."""
        return self._contacts_and_walls()[0]

    def _contacts_and_walls(self):
        """:meth:`contacts` and the force on each of the six walls (6, 3) from the same
        evaluation at the current state."""
        force, torque, wall_force = self.force.copy(), self.torque.copy(), self.wall_force.copy()
        (first, second, f, point, xi), n_rec, _, _ = self._evaluate(record=True)
        on_walls = self.wall_forces()
        self.force[:], self.torque[:], self.wall_force[:] = force, torque, wall_force
        second = second[:n_rec].copy()
        wall = second < 0
        second[wall] = -1 - self.walls.index[-1 - second[wall]]
        return dict(contact_first=first[:n_rec], contact_second=second,
                    contact_force=f[:n_rec], contact_point=point[:n_rec],
                    tangential_displacement=xi[:n_rec]), on_walls

    def wall_forces(self):
        """Force (N) the particles exert on each of the six walls, shape (6, 3); zero for a
        wall the run does not have. From the last step's force evaluation."""
        out = np.zeros((len(WALL_LABELS), 3))
        out[self.walls.index] = self.wall_force
        return out

    def state(self, copy_constants=True, into=None):
        """A copy of the particle state and stage time (dict of arrays). With
        ``copy_constants`` False the radii and masses are the engine's own arrays (a run
        never changes them): what the guard's last good state keeps. ``into``, a dict of
        ``position``, ``velocity`` and ``angular_velocity`` arrays (n, 3), receives those
        copies instead of new arrays."""
        constant = (lambda a: a.copy()) if copy_constants else (lambda a: a)  # noqa: E731
        moving = dict(position=self.pos, velocity=self.vel, angular_velocity=self.omega)
        if into is None:
            copies = {k: a.copy() for k, a in moving.items()}
        else:
            for k, a in moving.items():
                np.copyto(into[k], a)
            copies = {k: into[k] for k in moving}
        return dict(time=self.time, step=self.step, **copies, radius=constant(self.radius),
                    mass=constant(self.mass),
                    wall_labels=list(self.walls.labels),
                    wall_position=self.walls_position_now().copy(),
                    wall_velocity=self.w_vel.copy())

    def full_state(self):
        """:meth:`state` with the contacts and wall forces of the current state, both from one
        force evaluation at it (so Eq. 1 and Eq. 2 see the same forces; a step's own
        evaluation is at Gear-5's predicted state)."""
        s = self.state()
        contacts, on_walls = self._contacts_and_walls()
        s.update(contacts)
        s["wall_force"] = on_walls
        return s


def walls_of_state(state):
    """The :class:`Walls` saved with a state dict."""
    return Walls(list(state["wall_labels"]), state["wall_position"],
                 np.zeros((len(state["wall_labels"]), 3)))


# -- stages ---------------------------------------------------------------------------------

@dataclass
class SettleResult:
    state: dict                 # the settled state (full_state)
    time: np.ndarray            # sample times (s)
    kinetic_energy: np.ndarray  # J at each sample
    snapshots: dict             # requested time -> (actual time, positions (N,3))
    dt: float


def settle(scene, particles=None, progress_every=5.0, checkpoint=None):
    """Stage 1: settle under gravity until the kinetic energy stays below
    ``settle.kinetic_energy_threshold`` for a trailing ``settle.window`` (s), and not before
    the last requested snapshot time.

    Judging over a window matters: a lightly damped frictionless packing keeps a slowly
    decaying bounce whose kinetic energy passes through near-zero twice a period.
    Raises :class:`SettleError` (with the last state) when ``settle.max_time`` passes first.
    With a :class:`granular.checkpoint.Checkpoint` the run saves itself periodically and
    resumes from a matching checkpoint.
    """
    from .checkpoint import restore_engine
    s = scene.settle
    pending = sorted(s.snapshot_times)
    resumed = checkpoint.load() if checkpoint is not None else None
    if resumed is not None:
        eng = restore_engine(scene, resumed[0])
        saved = resumed[1]
        times, kes = list(saved["time"]), list(saved["ke"])
        snaps = {float(t): (float(at), p) for t, at, p in
                 zip(saved["snap_req"], saved["snap_time"], saved["snap_pos"])}
    else:
        particles = generate.particles(scene) if particles is None else particles
        eng = Engine(scene, particles, align=s.sample_interval)
        times, kes = [0.0], [eng.ke]
        snaps = {t: (0.0, eng.pos.copy()) for t in pending if t <= 0.0}
    win = max(1, int(round(s.window / s.sample_interval)))
    prog = Progress("settle", eng.n, s.max_time, progress_every)

    def settled():
        return len(kes) > win and max(kes[-win - 1:]) < s.kinetic_energy_threshold

    def on_sample(e):
        times.append(e.time)
        kes.append(e.ke)
        for t in [t for t in pending if t not in snaps and e.time >= t - 0.5 * e.dt]:
            snaps[t] = (e.time, e.pos.copy())
        done = e.time >= max(s.window, *pending, 0.0) - 0.5 * e.dt and settled()
        if not done and checkpoint is not None and checkpoint.due(e):
            req = sorted(snaps)
            checkpoint.save(e, {"time": times, "ke": kes, "snap_req": np.array(req, float),
                                "snap_time": np.array([snaps[t][0] for t in req], float),
                                "snap_pos": np.array([snaps[t][1] for t in req],
                                                     float).reshape(len(req), e.n, 3)})
        return done

    eng.run(0.0, s.sample_interval, on_sample, prog, end_step=int(round(s.max_time / eng.dt)))
    prog.update(eng.time, eng.step, eng.ke, force=True)
    if not settled():
        raise SettleError(
            f"settling did not finish: after settle.max_time = {s.max_time:g} s the kinetic "
            f"energy over the last settle.window = {s.window:g} s peaks at "
            f"{max(kes[-win - 1:]):.4g} J, above settle.kinetic_energy_threshold = "
            f"{s.kinetic_energy_threshold:g} J. Raise max_time or the threshold.",
            eng.full_state())
    return SettleResult(eng.full_state(), np.array(times), np.array(kes), snaps, eng.dt)


@dataclass
class CompactResult:
    state: dict               # final state (full_state)
    time: np.ndarray          # sample times (s)
    wall_force: np.ndarray    # (time, 6, 3) force of the particles on each wall (N)
    wall_position: np.ndarray  # (time, 6) coordinate of each wall along its axis (m), NaN if absent
    box_lower: np.ndarray     # (time, 3) box bounds (m), see stress.box_bounds
    box_upper: np.ndarray
    stress_eq1: np.ndarray    # (time, 3, 3) Eq. 1 over the current box (Pa)
    kinetic_energy: np.ndarray
    weight: float             # N: total mass times |g|
    dt: float


def compact(scene, state, progress_every=5.0, checkpoint=None):
    """Stage 2: the wall ``compact.wall`` placed touching the outermost particle moves at
    ``compact.velocity`` for ``compact.duration``; wall reactions and Eq. 1 sampled every
    ``compact.sample_interval``. Checkpoints as in :func:`settle`."""
    from .checkpoint import restore_engine
    c = scene.compact
    keys = ("time", "wall_force", "wall_position", "lower", "upper", "eq1", "ke")
    resumed = checkpoint.load() if checkpoint is not None else None
    if resumed is not None:
        eng = restore_engine(scene, resumed[0])
        rows = {k: list(resumed[1][k]) for k in keys}
    else:
        eng = Engine(scene, state, walls_of_state(state), align=c.sample_interval)
        eng.place_wall(c.wall, c.velocity)
        rows = {k: [] for k in keys}
    prog = Progress("compact", eng.n, c.duration, progress_every)

    def on_sample(e):
        full = e.full_state()
        lower, upper = stress.box_bounds(full)
        pos = np.full(len(WALL_LABELS), np.nan)
        pos[e.walls.index] = e.walls_position_now()
        for k, v in (("time", e.time), ("wall_force", full["wall_force"]), ("wall_position", pos),
                     ("lower", lower), ("upper", upper),
                     ("eq1", stress.eq1(full, float(np.prod(upper - lower)))), ("ke", e.ke)):
            rows[k].append(v)
        if checkpoint is not None and checkpoint.due(e):
            checkpoint.save(e, rows)

    if resumed is None:
        on_sample(eng)
    eng.run(0.0, c.sample_interval, on_sample, prog, end_step=int(round(c.duration / eng.dt)))
    prog.update(eng.time, eng.step, eng.ke, force=True)
    a = {k: np.array(v) for k, v in rows.items()}
    return CompactResult(eng.full_state(), a["time"], a["wall_force"], a["wall_position"],
                         a["lower"], a["upper"], a["eq1"], a["ke"],
                         float(eng.mass.sum() * np.linalg.norm(eng.gravity)), eng.dt)


def trajectory(scene, particles, duration, interval, progress_every=5.0):
    """Run a (hand-made) scene for ``duration`` (s), keeping the full state every
    ``interval`` (s), the first at t = 0. Returns ``(list of states, dt)``."""
    eng = Engine(scene, particles, align=interval)
    frames = [eng.full_state()]
    prog = Progress("trajectory", eng.n, duration, progress_every)
    eng.run(duration, interval, lambda e: frames.append(e.full_state()), prog)
    return frames, eng.dt
