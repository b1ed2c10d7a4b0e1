"""The simulation engine: one scene's particles, walls, neighbour list and integrator state
(the groups of :mod:`granular.engine.state`), stepped by the kernels, guarded, sampled,
snapshotted and restored.

Units: SI (s, m, kg, N, J). Stage time starts at 0 in each stage; the state carried from one
stage to the next is positions, velocities, angular velocities and the tangential
displacements of the contacts; integrator derivatives are re-initialised from the forces at
each stage start (``acc`` from the first force evaluation, higher ones zero), so a stage run
from a file behaves exactly like one run straight after its predecessor.

Walls are the box planes a scene lists (``box.walls``); see :mod:`granular.engine.contact`
for their normals and sign conventions.
"""

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..model.materials import pair_coefficients, wall_coefficients
from ..model.generate import explicit_particles
from ..model.scene import WALL_LABELS, Scene, defaults, wall_normal, wall_sign
from ..model.timestep import auto_dt, choose_dt, time_scales
from . import allocator, cache, neighbours, parallel, state
from .contact import count_contacts, elastic_energy, forces
from .integrate import SCHEMES, advance, kinetic_energy
from .status import Status

log = logging.getLogger("granular")

_AXIS = {"x": 0, "y": 1, "z": 2}
_DEFAULT_SKIN = 0.3   # of the largest radius: fewer rebuilds while particles fall fast
SKIN_GROWTH = 3.0     # the widest skin, over the narrowest (neighbours.adaptive_skin)

COUNTERS = ("step", "ke", "max_overlap_seen", "n_rebuilds")
"""The engine's scalars a snapshot keeps beside its state groups."""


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


@dataclass
class WallSet:
    """The walls of a run as a scene or a state names them: labels, each wall's coordinate
    along its axis (m) and velocity (m/s); the inward normals, plane offsets
    (``n . x = offset``) and their rates follow."""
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
        self.sign = np.array([wall_sign(lb) for lb in self.labels], dtype=float)

    @property
    def offset(self):
        return self.sign * self.position

    @property
    def speed(self):
        """Rate of change of each offset (m/s): ``n . v``."""
        return np.einsum("wi,wi->w", self.normal, self.velocity) if len(self.labels) else np.zeros(0)

    @classmethod
    def of_scene(cls, scene):
        labels = list(scene.box.walls)
        return cls(labels, [scene.box.bound(lb) for lb in labels])

    @classmethod
    def of_state(cls, s):
        """The walls saved with a state dict, at rest."""
        return cls(list(s["wall_labels"]), s["wall_position"],
                   np.zeros((len(s["wall_labels"]), 3)))


class Engine:
    """A DEM run over one scene.

    ``particles`` is a dict as made by :func:`granular.model.generate.particles` and may carry
    ``contact_first``, ``contact_second``, ``tangential_displacement`` (the contacts of a
    saved state, walls as ``-1-wall_index``) whose history is restored. The state lives in the
    groups ``particles``, ``neighbours``, ``walls`` (:mod:`granular.engine.state`), with the
    constants ``law`` and ``stepping``; ``wallset`` names the walls.

    ``dt`` None takes the scene's (:func:`granular.model.timestep.choose_dt`); with ``align``
    (s) an ``auto`` step is shortened to the next whole fraction of that interval.

    The guard stops a run with :class:`InstabilityError` on non-finite values, on an overlap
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
    """

    def __init__(self, scene, particles, walls=None, dt=None, max_energy_jump=None,
                 align=None):
        allocator.keep_large_arrays_mapped()    # rebuilds' freed lists leave the resident set
        cache.compile_once("engine", _warm_up, log)   # one process per machine compiles
        self.scene = scene
        self.particles = state.particles(*(particles[k] for k in (
            "position", "velocity", "angular_velocity", "radius", "mass")))
        p = self.particles
        self.n = len(p.radius)
        pair = pair_coefficients(scene)
        self.law = state.Law(bool(scene.frictional), scene.contact.alpha == 1.5, pair.kn,
                             pair.kt, pair.gamma_n, pair.gamma_t, pair.mu)
        self.time_scales = None
        if dt is None:
            dt, self.time_scales = choose_dt(scene, p.pos, p.vel, p.radius, p.mass)
            if self.time_scales.wall_limited and scene.integrator.dt == "auto":
                log.info("dt: auto = %.3g s, %s", dt, self.time_scales.limited_by())
            if align is not None and scene.integrator.dt == "auto":
                # a whole number of steps per sample: samples, snapshots and the end of a
                # stage fall on their nominal times (the step only gets smaller)
                dt = align / math.ceil(align / dt * (1.0 - 1e-12))
        # the list's skin (m) grows while particles move fast (neighbours.adaptive_skin)
        skin_min = (scene.integrator.skin if scene.integrator.skin is not None
                    else _DEFAULT_SKIN * float(p.radius.max()))
        self.stepping = state.Stepping(SCHEMES[scene.integrator.scheme], float(dt),
                                       np.array(scene.gravity, dtype=float),
                                       scene.guard.max_overlap_fraction, skin_min,
                                       SKIN_GROWTH * skin_min, parallel.threads())
        self.step = 0
        self.ke = kinetic_energy(p)
        self.n_rebuilds = 0
        self.max_overlap_seen = 0.0   # largest overlap / smaller radius met so far
        if max_energy_jump is None:
            max_energy_jump = scene.guard.max_energy_jump
        self.max_energy_jump = np.inf if max_energy_jump is None else float(max_energy_jump)
        self.max_energy_growth = 0.0  # largest (E - W - running min) / energy scale so far
        self._energy = None           # guard bookkeeping, started by the first run()
        self.failure = None           # the guard's stop, if any (Failure)
        self.neighbours = state.Neighbours(np.zeros(self.n + 1, dtype=np.int64),
                                           np.zeros(0, dtype=np.int64), np.zeros((0, 3)),
                                           np.empty_like(p.pos), skin_min)
        self.walls = None
        self._set_walls(walls if walls is not None else WallSet.of_scene(scene))
        self._rebuild()
        if "contact_first" in particles:
            self._restore_history(particles)
        self._initial_forces()
        # the last good sample's copies, refilled at every sample (see _keep_good)
        self._good_arrays = {k: np.empty_like(p.pos) for k in _GOOD}
        self._good_pairs = (np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64),
                            np.empty((0, 3)))
        self._keep_good()

    @property
    def dt(self):
        """The time step (s)."""
        return self.stepping.dt

    @property
    def frictional(self):
        return self.law.frictional

    @property
    def time(self):
        """Stage time (s)."""
        return self.step * self.stepping.dt

    # -- set-up ------------------------------------------------------------------------
    def _set_walls(self, wallset):
        """Make the walls group of ``wallset``, keeping the tangential history of the walls
        that stay."""
        nw = len(wallset.labels)
        xi = np.zeros((self.n if self.frictional else 0, nw, 3))
        old = self.walls
        if old is not None and old.xi.size and self.frictional:
            for k, lb in enumerate(wallset.labels):
                if lb in self.wallset.labels:
                    xi[:, k] = old.xi[:, self.wallset.labels.index(lb)]
        offset = np.ascontiguousarray(wallset.offset)
        self.wallset = wallset
        law = np.array([wall_coefficients(self.scene, lb) for lb in wallset.labels],
                       dtype=float).reshape(nw, 5)
        self.walls = state.Walls(np.ascontiguousarray(wallset.normal), offset, np.ascontiguousarray(wallset.speed),
                                 np.ascontiguousarray(wallset.velocity), offset.copy(),
                                 offset.copy(), np.zeros(self.n, dtype=np.int64), xi,
                                 np.zeros((nw, 3)), np.zeros(1), law)
        if old is not None:       # walls changed under a list: mask them again
            self._mask_walls()

    def _rebuild(self):
        """A new list and wall mask at the current state
        (:func:`granular.engine.neighbours.rebuild_list`)."""
        self.walls.ref[:] = self.walls.offset    # the mask is made for the walls as they are
        self.neighbours = neighbours.rebuild_list(self.stepping, self.frictional, self.particles,
                                                  self.neighbours, self.walls)
        self.n_rebuilds += 1

    def _mask_walls(self):
        """The walls each particle may touch while the list holds, from the list's reference
        positions and the walls where they are now
        (:func:`granular.engine.neighbours.wall_mask`)."""
        self.walls.ref[:] = self.walls.offset
        neighbours.wall_mask(self.walls, self.neighbours, self.particles.radius)

    def _restore_history(self, particles):
        if not self.frictional:
            return
        first = np.asarray(particles["contact_first"], dtype=np.int64)
        second = np.asarray(particles["contact_second"], dtype=np.int64)
        xi = np.asarray(particles["tangential_displacement"], dtype=float)
        pair = second >= 0
        nl = self.neighbours
        # xi is stored for the (first, second) orientation; place_history turns it for i < j
        neighbours.place_history(nl.start, nl.j, first[pair], second[pair],
                                 np.ascontiguousarray(xi[pair]), nl.xi)
        for a, b, x in zip(first[~pair], second[~pair], xi[~pair]):
            label = WALL_LABELS[-1 - b]
            if label in self.wallset.labels:
                self.walls.xi[a, self.wallset.labels.index(label)] = x

    def _initial_forces(self):
        """Forces at the current state without advancing history: a (and the angular one)
        from them, Gear's higher derivatives zero."""
        self._evaluate()
        p = self.particles
        p.acc[:] = p.force * p.inv_mass[:, None] + self.stepping.gravity
        if self.frictional:
            p.alpha[:] = p.torque * p.inv_inertia[:, None]
        for a in (p.d3, p.d4, p.d5, p.o3, p.o4, p.o5):
            a[:] = 0.0

    def _evaluate(self, record=False):
        """One force evaluation at the current state (history not advanced): ``(records,
        n_recorded, max_overlap_ratio, particle)``, the contacts recorded when ``record``."""
        p, nl, w = self.particles, self.neighbours, self.walls
        n_cap = count_contacts(p, nl, w) if record else 0    # records sized exactly
        rec = state.records(n_cap)
        n_rec, worst, q = forces(p, nl, w, self.law, 0.0, False, rec)
        if n_rec != n_cap:      # count_contacts tests every pair of the list and every wall
            raise RuntimeError(f"internal error at t = {self.time:.6g} s: the kernels found "
                               f"{n_rec} of the {n_cap} contacts in touch (the wall mask left "
                               f"some out)")
        return rec, n_rec, worst, q

    # -- walls ---------------------------------------------------------------------------
    def place_wall(self, label, velocity_along_axis):
        """Add (or move) wall ``label`` so that it touches the outermost particle, moving at
        ``velocity_along_axis`` (m/s, signed along its axis); stage time restarts at 0."""
        ax = _AXIS[label[0]]
        top = label.endswith("max")
        x = self.particles.pos[:, ax]
        radius = self.particles.radius
        touch = (x + radius).max() if top else (x - radius).min()
        # the overlap the kernels compute, R - |x - wall|, must not come out a rounding error
        # above zero: at h > 0 the dashpot would already push with gamma m v_n
        away = np.inf if top else -np.inf
        while (radius - ((touch - x) if top else (x - touch))).max() > 0.0:
            touch = np.nextafter(touch, away)
        labels = list(self.wallset.labels)
        position = list(self.walls_position_now())
        velocity = list(self.wallset.velocity)
        v = np.zeros(3)
        v[ax] = velocity_along_axis
        if label in labels:
            k = labels.index(label)
            position[k], velocity[k] = touch, v
        else:
            labels.append(label)
            position.append(touch)
            velocity.append(v)
        self._set_walls(WallSet(labels, position, velocity))
        self.step = 0
        self._initial_forces()
        self._keep_good()
        self.walls.work[0] = 0.0
        self._energy = None

    def walls_position_now(self):
        """Each wall's coordinate along its axis now (m)."""
        return self.wallset.sign * self.walls.offset

    # -- running ---------------------------------------------------------------------------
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
        if self._energy is None:
            self._energy_start()
        self.stepping = self.stepping._replace(threads=parallel.threads())
        while self.step < end:
            target = min(end, (self.step // every + 1) * every)
            while self.step < target:
                done, status, worst, q, ke, self.neighbours, rebuilt = advance(
                    target - self.step, self.step, self.stepping, self.law, self.particles,
                    self.neighbours, self.walls)
                self.step += done
                self.ke = ke
                self.max_overlap_seen = max(self.max_overlap_seen, worst)
                self.n_rebuilds += rebuilt      # advance rebuilds the list when it must
                if status != Status.DONE:
                    self._fail(Status(status), worst, q)
            self._check_energy()
            self._keep_good()
            if progress is not None:
                progress.update(self.time, self.step, self.ke)
            if on_sample is not None and on_sample(self):
                return

    @property
    def threads(self):
        """Kernel threads of the last :meth:`run` (:mod:`granular.engine.parallel`)."""
        return self.stepping.threads

    # -- the guard -------------------------------------------------------------------------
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

    # -- snapshot and restore --------------------------------------------------------------
    def groups(self):
        """The state groups by name (what a snapshot holds)."""
        return {"particles": self.particles, "neighbours": self.neighbours,
                "walls": self.walls}

    def snapshot(self):
        """Everything needed to continue this run exactly: a flat dict of arrays, every field
        of the state groups (``group.field``), the :data:`COUNTERS`, ``dt`` and the walls'
        labels. :meth:`restore` takes it back."""
        out = {}
        for name, group in self.groups().items():
            out.update({k: np.array(v, copy=True)
                        for k, v in state.fields_of(group, name).items()})
        out.update({k: np.array(getattr(self, k)) for k in COUNTERS})
        out["dt"] = np.array(self.dt)
        out["wall_labels"] = np.array(self.wallset.labels, dtype="U5")
        return out

    @classmethod
    def restore(cls, scene, snap):
        """An engine continuing exactly from a :meth:`snapshot` of ``scene``'s run. Raises
        KeyError when the snapshot lacks a field of the groups (another layout)."""
        labels = [str(x) for x in snap["wall_labels"]]
        sign = np.array([wall_sign(lb) for lb in labels])
        groups = {"particles": state.group_from(state.Particles, snap, "particles"),
                  "neighbours": state.group_from(state.Neighbours, snap, "neighbours"),
                  "walls": state.group_from(state.Walls, snap, "walls")}
        p = groups["particles"]
        eng = cls(scene, dict(position=p.pos, velocity=p.vel, angular_velocity=p.omega,
                              radius=p.radius, mass=p.mass),
                  WallSet(labels, sign * groups["walls"].offset0, groups["walls"].vel),
                  dt=float(snap["dt"]))
        eng.particles, eng.neighbours, eng.walls = (groups[k] for k in
                                                    ("particles", "neighbours", "walls"))
        for k in COUNTERS:
            setattr(eng, k, type(getattr(eng, k))(snap[k]))
        eng.last_good = eng.state()
        return eng

    # -- output ----------------------------------------------------------------------------
    def _forces_kept(self):
        """A context in which a force evaluation leaves the engine's forces as they were."""
        return _Kept(self)

    def contacts(self):
        """The contacts of the current state: dict of ``contact_first``, ``contact_second``
        (wall as ``-1-wall_index`` of the six labels), ``contact_force`` (on first, N),
        ``contact_point`` (m), ``tangential_displacement`` (m). Leaves the state unchanged."""
        return self._contacts_and_walls()[0]

    def _contacts_and_walls(self):
        """:meth:`contacts` and the force on each of the six walls (6, 3) from the same
        evaluation at the current state."""
        with self._forces_kept():
            rec, n_rec, _, _ = self._evaluate(record=True)
            on_walls = self.wall_forces()
        second = rec.second[:n_rec].copy()
        wall = second < 0
        second[wall] = -1 - self.wallset.index[-1 - second[wall]]
        return dict(contact_first=rec.first[:n_rec], contact_second=second,
                    contact_force=rec.force[:n_rec], contact_point=rec.point[:n_rec],
                    tangential_displacement=rec.xi[:n_rec]), on_walls

    def wall_forces(self):
        """Force (N) the particles exert on each of the six walls, shape (6, 3); zero for a
        wall the run does not have. From the last step's force evaluation."""
        out = np.zeros((len(WALL_LABELS), 3))
        out[self.wallset.index] = self.walls.force
        return out

    def state(self, copy_constants=True, into=None):
        """A copy of the particle state and stage time (dict of arrays). With
        ``copy_constants`` False the radii and masses are the engine's own arrays (a run
        never changes them): what the guard's last good state keeps. ``into``, a dict of
        ``position``, ``velocity`` and ``angular_velocity`` arrays (n, 3), receives those
        copies instead of new arrays."""
        p = self.particles
        moving = {name: getattr(p, f) for name, f in _GOOD.items()}
        if into is None:
            copies = {k: a.copy() for k, a in moving.items()}
        else:
            for k, a in moving.items():
                np.copyto(into[k], a)
            copies = {k: into[k] for k in moving}
        constant = (lambda a: a.copy()) if copy_constants else (lambda a: a)  # noqa: E731
        return dict(time=self.time, step=self.step, **copies, radius=constant(p.radius),
                    mass=constant(p.mass), wall_labels=list(self.wallset.labels),
                    wall_position=self.walls_position_now().copy(),
                    wall_velocity=self.walls.vel.copy())

    def full_state(self):
        """:meth:`state` with the contacts and wall forces of the current state, both from one
        force evaluation at it (so Eq. 1 and Eq. 2 see the same forces; a step's own
        evaluation is at Gear-5's predicted state)."""
        s = self.state()
        contacts, on_walls = self._contacts_and_walls()
        s.update(contacts)
        s["wall_force"] = on_walls
        return s


def _warm_up():
    """Run every kernel an engine uses once, on two frictional spheres touching the floor
    and a side wall, so that numba compiles and caches them all
    (:func:`granular.engine.cache.compile_once`)."""
    sc = Scene.from_mapping({
        "particles": {"explicit": {"position": [[0.03, 0.05, 0.0299], [0.05, 0.05, 0.09]],
                                   "radius": 0.03, "overlap_tolerance": 0.01}},
        "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.1, 0.1, None],
                "walls": ["x_min", "z_min"]},
        "contact": {"friction": 0.3}, "checkpoint": {"interval": None}})
    eng = Engine(sc, explicit_particles(sc))
    eng.run(4 * eng.dt, 2 * eng.dt)
    eng.place_wall("z_max", -0.01)
    eng.run(4 * eng.dt, 2 * eng.dt)
    eng.full_state()


_GOOD = {"position": "pos", "velocity": "vel", "angular_velocity": "omega"}
"""The state dict's moving arrays and their fields of :class:`granular.engine.state.Particles`:
what the last good sample copies (its history is kept sparse beside them)."""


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
