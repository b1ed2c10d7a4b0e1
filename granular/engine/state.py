"""The engine's state, defined once: the groups of arrays that the kernels, the engine, its
checkpoint and its last good copy all use.

Units: SI (m, m/s, m/s^2, rad/s, kg, kg m^2, N, N m, J, s). Vectors are rows of (N, 3)
C-contiguous float64 arrays; walls and contacts follow :mod:`granular.engine.contact`.

Each group is a ``NamedTuple``, which numba types as a struct, so a kernel takes a few groups
instead of forty arrays, and whatever iterates over a group's ``_fields`` (the checkpoint,
:func:`fields_of`, :func:`group_from`) picks up an array added to it. Arrays are updated in
place; a group whose arrays are replaced (a rebuilt neighbour list) is a new tuple.

- :class:`Particles`: what each particle carries, its motion and Gear-5 derivatives, the
  forces of the last evaluation and its constants.
- :class:`Neighbours`: the Verlet list, the tangential history of its pairs, where it was
  built and its skin.
- :class:`Walls`: the plane walls, their motion, the wall mask made with the list, the
  tangential history of the wall contacts, their forces, the work of the moving walls and
  each wall's contact law (its material may differ from the particles').
- :class:`Law`: the contact law's constants (paper Eq. 5).
- :class:`Stepping`: the integrator's constants.
- :class:`Records`: the contacts of one evaluation, as the datasets store them.
- :class:`Blocks`: the fixed row blocks of a parallel step and each block's scratch
  (:mod:`granular.engine.parallel` cuts them, :func:`granular.engine.neighbours.make_blocks`
  makes them for a list).
"""

from typing import NamedTuple

import numpy as np


class Particles(NamedTuple):
    """Per-particle state, (N, 3) unless noted. Gear-5 keeps unscaled derivatives."""
    pos: np.ndarray          # m, centres
    vel: np.ndarray          # m/s
    acc: np.ndarray          # m/s^2
    d3: np.ndarray           # m/s^3 .. m/s^5: 3rd to 5th time derivatives (Gear-5)
    d4: np.ndarray
    d5: np.ndarray
    omega: np.ndarray        # rad/s, angular velocity
    alpha: np.ndarray        # rad/s^2, angular acceleration
    o3: np.ndarray           # its 1st to 3rd derivatives (Gear-5)
    o4: np.ndarray
    o5: np.ndarray
    force: np.ndarray        # N, contact forces of the last evaluation
    torque: np.ndarray       # N m, their torques
    radius: np.ndarray       # (N,) m
    mass: np.ndarray         # (N,) kg
    inv_mass: np.ndarray     # (N,) 1/kg
    inertia: np.ndarray      # (N,) kg m^2, 2/5 m R^2 (solid sphere)
    inv_inertia: np.ndarray  # (N,) 1/(kg m^2)


class Neighbours(NamedTuple):
    """The Verlet list (:mod:`granular.engine.neighbours`): the partners of particle i are
    ``j[start[i]:start[i+1]]``, increasing, all > i."""
    start: np.ndarray        # (N+1,) int64
    j: np.ndarray            # (P,) int64
    xi: np.ndarray           # (P, 3) m, tangential history of each pair; (0, 3) frictionless
    ref: np.ndarray          # (N, 3) m, positions where the list was built
    skin: float              # m


class Walls(NamedTuple):
    """Plane walls ``normal . x = offset`` (inward unit normals), W of them."""
    normal: np.ndarray       # (W, 3)
    offset0: np.ndarray      # (W,) m, offset at stage time 0
    speed: np.ndarray        # (W,) m/s, rate of the offset: offset = offset0 + speed t
    vel: np.ndarray          # (W, 3) m/s
    offset: np.ndarray       # (W,) m, now
    ref: np.ndarray          # (W,) m, offsets when the wall mask was made
    mask: np.ndarray         # (N,) int64, bit w: wall w may touch particle i (with the list)
    xi: np.ndarray           # (N, W, 3) m, tangential history; (0, W, 3) frictionless
    force: np.ndarray        # (W, 3) N, force of the particles on each wall
    work: np.ndarray         # (1,) J, work of the moving walls on the particles this stage
    law: np.ndarray          # (W, 5) each wall's contact law: kn, kt (Pa), gamma_n, gamma_t
    #                          (1/s), mu: the columns WALL_KN .. WALL_MU below


WALL_KN, WALL_KT, WALL_GAMMA_N, WALL_GAMMA_T, WALL_MU = range(5)
"""The columns of :attr:`Walls.law`, in the order of
:class:`granular.model.materials.Coefficients`."""


class Law(NamedTuple):
    """The constants of the law between two particles: ``kn = (2/3) E/(1-nu^2)``,
    ``kt = (8/3) G/(2-nu)`` (Pa); the walls' own are in :attr:`Walls.law`."""
    frictional: bool         # a mu > 0, the particles' or a wall's: tangential force,
    #                          torques and rotation
    hertz: bool              # alpha = 3/2 (else Hooke, alpha = 1)
    kn: float
    kt: float
    gamma_n: float           # 1/s
    gamma_t: float           # 1/s
    mu: float
    # the tangential law's variant (granular.model.scene.Tangential; read once a pass):
    variant: bool | None     # True: not this project's law, the kernels take
    #                          _tangential_variant; None for this project's, so that numba
    #                          compiles the kernels for it with that branch folded away
    cap: int                 # the cap's normal force: CAP_TOTAL, CAP_ELASTIC or CAP_REPULSIVE
    dashpot_in_cap: bool     # the spring + dashpot sum is capped (else the spring alone)
    project: bool            # history advanced, then projected (else turned, length kept)
    rescale_total: bool      # sliding: spring + dashpot at the cap (else the spring alone)
    stiffness_ratio: float   # k_t over the normal secant stiffness; 0: Mindlin, kt sqrt(R h)


CAP_TOTAL, CAP_ELASTIC, CAP_REPULSIVE = range(3)
"""The values of :attr:`Law.cap`: the Coulomb cap's normal force |F_n^e + F_n^v|, |F_n^e| or
max(F_n^e + F_n^v, 0)."""


def law(frictional, hertz, kn, kt, gamma_n, gamma_t, mu, tangential):
    """The :class:`Law` of these constants and the tangential variant ``tangential`` (a
    :class:`granular.model.scene.Tangential`)."""
    t = tangential
    cap = {"total": CAP_TOTAL, "elastic": CAP_ELASTIC, "repulsive": CAP_REPULSIVE}[t.cap]
    default = (t.cap, t.dashpot_in_cap, t.history, t.rescale, t.stiffness) == (
        "total", True, "rotate_keep_length", "spring", "mindlin")
    return Law(bool(frictional), bool(hertz), float(kn), float(kt), float(gamma_n),
               float(gamma_t), float(mu), None if default else True, cap,
               bool(t.dashpot_in_cap),
               t.history == "project", t.rescale == "total",
               float(t.stiffness_ratio) if t.stiffness == "ratio" else 0.0)


class Stepping(NamedTuple):
    """The integrator's constants."""
    scheme: int              # GEAR5 or VERLET (granular.engine.integrate)
    dt: float                # s
    gravity: np.ndarray      # (3,) m/s^2
    max_overlap: float       # guard: the largest overlap over the smaller radius
    skin_min: float          # m, the list's skin at rest
    skin_max: float          # m, its widest (granular.engine.neighbours.adaptive_skin)
    threads: int             # kernel threads: 1 serial, more parallel (granular.engine.parallel)


class Records(NamedTuple):
    """Contacts of one evaluation: ``first``, ``second`` (``-1-w`` for wall w), the force on
    first (N), the contact point (m) and the tangential displacement xi (m)."""
    first: np.ndarray        # (C,) int64
    second: np.ndarray       # (C,) int64
    force: np.ndarray        # (C, 3)
    point: np.ndarray        # (C, 3)
    xi: np.ndarray           # (C, 3)


class Blocks(NamedTuple):
    """The fixed blocks of a parallel step and each block's scratch (B blocks):
    ``rows`` (B+1,) the boundaries of the row (and particle) blocks; ``far_j`` (B, F) and
    ``far_f`` (B, F, 6) the reactions (force and torque) on particles past a block, ``n_far``
    (B,) how many; ``wall`` (B, W, 3) each block's wall forces (N); ``worst`` (B,),
    ``worst_p`` (B,) its largest overlap ratio and particle; ``energy`` (B,) twice its
    kinetic energy (J) and ``rebuild`` (B,) whether it asks for a list rebuild."""
    rows: np.ndarray
    far_j: np.ndarray
    far_f: np.ndarray
    n_far: np.ndarray
    wall: np.ndarray
    worst: np.ndarray
    worst_p: np.ndarray
    energy: np.ndarray
    rebuild: np.ndarray


def particles(position, velocity, angular_velocity, radius, mass):
    """A :class:`Particles` group of new contiguous arrays: the given motion and constants,
    every derivative and force zero."""
    c = lambda a: np.array(a, dtype=float, order="C")   # noqa: E731
    pos, vel, omega, radius, mass = (c(a) for a in (position, velocity, angular_velocity,
                                                      radius, mass))
    inertia = 0.4 * mass * radius ** 2
    fields = dict(pos=pos, vel=vel, omega=omega, radius=radius, mass=mass,
                  inv_mass=1.0 / mass, inertia=inertia, inv_inertia=1.0 / inertia)
    return Particles(**{f: fields[f] if f in fields else np.zeros_like(pos)
                        for f in Particles._fields})


def records(n=0):
    """:class:`Records` with room for ``n`` contacts (zero: the kernels record nothing)."""
    return Records(np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64), np.zeros((n, 3)),
                   np.zeros((n, 3)), np.zeros((n, 3)))


def fields_of(group, prefix):
    """``{prefix.field: value}`` of a group: how the checkpoint names its arrays."""
    return {f"{prefix}.{f}": v for f, v in zip(group._fields, group)}


def group_from(cls, values, prefix):
    """The group ``cls`` from :func:`fields_of`'s mapping ``values`` (copies, contiguous;
    scalar fields back to their Python type). Raises KeyError naming a missing field."""
    out = {}
    for f, kind in cls.__annotations__.items():
        v = values[f"{prefix}.{f}"]
        out[f] = kind(v) if kind in (bool, int, float) else np.array(v, order="C", copy=True)
    return cls(**out)
