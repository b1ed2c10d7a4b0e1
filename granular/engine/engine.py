"""The simulation engine: one scene's particles, walls, neighbour list and integrator state
(the groups of :mod:`granular.engine.state`), set up, stepped by the kernels
(:func:`granular.engine.integrate.advance`), sampled, snapshotted and restored.

Units: SI (s, m, kg, N, J). Stage time starts at 0 in each stage; the state carried from one
stage to the next is positions, velocities, angular velocities and the tangential
displacements of the contacts; integrator derivatives are re-initialised from the forces at
each stage start (``acc`` from the first force evaluation, higher ones zero), so a stage run
from a file behaves exactly like one run straight after its predecessor.

Walls are the box planes a scene lists (``box.walls``), named by a
:class:`granular.engine.walls.WallSet`; see :mod:`granular.engine.contact` for their normals
and sign conventions. The guard and the last good copy are in :mod:`granular.engine.guard`,
the failure types in :mod:`granular.engine.status` (importable from here too), the list's
rebuild in :mod:`granular.engine.neighbours`.
"""

import logging

import numpy as np

from ..model.generate import explicit_particles
from ..model.materials import pair_coefficients, wall_coefficients
from ..model.scene import WALL_LABELS, Scene, wall_sign
from ..model.timestep import align_dt, choose_dt
from . import allocator, cache, neighbours, parallel, state
from .contact import count_contacts, forces
from .guard import GOOD, Guard
from .integrate import SCHEMES, advance, kinetic_energy
from .status import Failure, InstabilityError, SettleError, SimulationError, Status
from .walls import WallSet, touching

__all__ = ["COUNTERS", "Engine", "Failure", "InstabilityError", "SettleError",
           "SimulationError", "WallSet"]

log = logging.getLogger("granular")

_AXIS = {"x": 0, "y": 1, "z": 2}
_DEFAULT_SKIN = 0.3   # of the largest radius: fewer rebuilds while particles fall fast
SKIN_GROWTH = 3.0     # the widest skin, over the narrowest (neighbours.adaptive_skin)

COUNTERS = ("step", "ke", "max_overlap_seen", "n_rebuilds")
"""The engine's scalars a snapshot keeps beside its state groups."""


class Engine(Guard):
    """A DEM run over one scene.

    ``particles`` is a dict as made by :func:`granular.model.generate.particles` and may carry
    ``contact_first``, ``contact_second``, ``tangential_displacement`` (the contacts of a
    saved state, walls as ``-1-wall_index``) whose history is restored. The state lives in the
    groups ``particles``, ``neighbours``, ``walls`` (:mod:`granular.engine.state`), with the
    constants ``law`` and ``stepping``; ``wallset`` names the walls.

    ``dt`` None takes the scene's (:func:`granular.model.timestep.choose_dt`); with ``align``
    (s) an ``auto`` step is shortened to the next whole fraction of that interval.

    The guard (:class:`granular.engine.guard.Guard`, a base of this class) stops a run with
    :class:`granular.engine.status.InstabilityError` on non-finite values, an excessive
    overlap or an energy jump with no source (``max_energy_jump``: the argument, else the
    scene's ``guard.max_energy_jump``), and rewinds the engine to its last good sample.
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
        self.law = state.law(scene.frictional, scene.contact.alpha == 1.5, pair.kn, pair.kt,
                             pair.gamma_n, pair.gamma_t, pair.mu, scene.contact.tangential)
        self.time_scales = None
        if dt is None:
            dt, self.time_scales = choose_dt(scene, p.pos, p.vel, p.radius, p.mass)
            if self.time_scales.wall_limited and scene.integrator.dt == "auto":
                log.info("dt: auto = %.3g s, %s", dt, self.time_scales.limited_by())
            if align is not None and scene.integrator.dt == "auto":
                dt = align_dt(dt, align)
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
        self.neighbours = state.Neighbours(np.zeros(self.n + 1, dtype=np.int64),
                                           np.zeros(0, dtype=np.int64), np.zeros((0, 3)),
                                           np.empty_like(p.pos), skin_min)
        self.walls = None
        self._set_walls(walls if walls is not None else WallSet.of_scene(scene))
        self._rebuild()
        if "contact_first" in particles:
            self._restore_history(particles)
        self._initial_forces()
        self._start_guard(max_energy_jump)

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
        self.walls = state.Walls(np.ascontiguousarray(wallset.normal), offset,
                                 np.ascontiguousarray(wallset.speed),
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
        touch = touching(label, self.particles.pos, self.particles.radius)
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

    # -- the current state, as the datasets take it ----------------------------------------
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
        moving = {name: getattr(p, f) for name, f in GOOD.items()}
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
    (:func:`granular.engine.cache.compile_once`; here, not there: it needs the engine, and
    the cache module is imported by every kernel module)."""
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
