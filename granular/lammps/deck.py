"""A scene as a LAMMPS input deck: atoms, the contact law, the walls, gravity and the dumps the
reader (:mod:`granular.lammps.dumps`) needs.

Units: SI (LAMMPS ``units si``): m, kg, s, N, Pa. Signs as :mod:`granular.engine.contact`:
a wall's force columns are the wall's force on the particle; particle ids are the state's
row index + 1.

The law of docs/physics.md, "Contact law", in ``pair_style granular`` (docs/lammps.md gives
each term and what departs):

- normal: Hertz ``hertz kn`` is ``kn sqrt(R_ij) h^1.5`` exactly. Hooke's stiffness
  ``kn R_ij`` depends on the pair, while ``hooke k`` is one number per pair of atom types, so
  the radii are binned into types (:func:`binning`) and each type pair takes the ``R_ij``
  that halves its range's error; the largest relative error over every pair the bins admit
  is kept below ``engine.stiffness_tolerance``, else the scene is refused.
- damping ``mass_velocity``: ``gamma_n m_ij v_n``, as the paper's dashpot.
- tangential ``mindlin kt x_gamma_t mu``: ``kt sqrt(R_ij h) xi`` with ``gamma_t m_ij v_t``
  (``x_gamma_t = gamma_t/gamma_n``), capped at ``mu |F_n^e + F_n^v|``; frictionless scenes
  take ``linear_nohistory 0 0`` (no tangential force). That is the ``contact.tangential``
  preset lammps exactly, and this project's default with the sliding rule docs/lammps.md
  states; the scene refuses every other variant on LAMMPS
  (:data:`granular.model.scene.LAMMPS_TANGENTIAL`).
- walls: one ``fix wall/gran`` per wall and radius group (``R_ij = R_i``, ``m_ij = m_i``),
  with the wall's own material (:func:`granular.model.materials.wall_coefficients`); the
  compacting wall is a plane region moved at ``compact.velocity`` (``fix wall/gran/region``).
  A group is a coarser bin of radii than a type (the types nest in it): LAMMPS has 32
  groups, and its MPI exchange has room for a limited number of wall fixes
  (:func:`max_groups`). The per-group fixes of a wall are summed into per-atom variables
  ``v_<wall>_<k>`` that the dump writes: the columns of one ``fix wall/gran ... contacts``.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..model.materials import pair_coefficients, wall_coefficients
from ..model.scene import WALL_LABELS, SceneError

MAX_TYPES = 240
"""The most atom types (radius bins) of a Hooke scene's pairs: a type pair is one
``pair_coeff`` line."""

MAX_GROUPS = 31
"""The most wall groups: LAMMPS has 32 groups, ``all`` one of them."""

EXCHANGE_BUDGET = 900
"""Values a wall fix may add to an atom that changes MPI rank, over every wall fix. Two ranks
of LAMMPS 2025 ran 80 frictional wall fixes with ``contacts`` (11 values each) and crashed
(``realloc(): invalid next size``) with 100: a buffer of about 1000 values."""

WALL_COLUMNS = ("flag", "fx", "fy", "fz", "cx", "cy", "cz", "radius")
"""The per-atom columns of ``fix wall/gran ... contacts`` (LAMMPS' fix_wall_gran.cpp): a
contact flag, the wall's force on the particle, the contact point and the radius."""

PAIR_COMPUTES = (
    "compute pl all pair/local dist dx dy dz force fx fy fz p1 p2 p3 p4 p10 p11 p12 "
    "cutoff radius",
    "compute pr all property/local patom1 patom2 cutoff radius",
)
"""The computes of the pair dump: ``fx fy fz`` is the normal force, ``p1 p2 p3`` the
tangential force on ``patom1``, ``p10 p11 p12`` ``x_1 - x_2`` (LAMMPS' pair_granular.cpp,
``single``). ``property/local`` needs ``cutoff radius`` as well, or LAMMPS finds the local
counts inconsistent."""

PAIR_COLUMNS = ("index", "c_pr[1]", "c_pr[2]") + tuple(f"c_pl[{k}]" for k in range(1, 16))
"""The columns of the pair dump, in the reader's names (:mod:`granular.lammps.dumps`)."""

ATOM_COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz",
                "radius", "mass", "fx", "fy", "fz")
"""The atom columns every dump has; each wall adds its eight :data:`WALL_COLUMNS`."""


class DeckError(SceneError):
    """A scene LAMMPS cannot run as this project's law, within the stated tolerance."""


@dataclass(frozen=True)
class Binning:
    """Atom types and wall groups of a scene's particles. ``types[i]`` (1-based) is particle
    i's type; ``r_pair[a, b]`` (m) the ``R_ij`` type pair (a+1, b+1) takes. The groups are
    coarser bins that nest the types (``group_of[a]``, 0-based, of type a+1) and ``r_wall[g]``
    (m) the ``R_ij = R_i`` group g takes against a wall. ``pair_error`` and ``wall_error``
    are the largest relative stiffness errors over every radius the bins admit."""

    types: np.ndarray
    r_pair: np.ndarray
    group_of: np.ndarray
    r_wall: np.ndarray
    pair_error: float
    wall_error: float

    @property
    def n(self):
        """Atom types."""
        return len(self.r_pair)

    @property
    def groups(self):
        """Wall groups."""
        return len(self.r_wall)


def _harmonic(a, b):
    return 2.0 * a * b / (a + b)


def _bins(radius, n):
    """``(bin of each radius, low, high)``: ``radius`` (m) in ``n`` bins of equal width
    over its range, and each bin's smallest and largest radius."""
    lo_r, hi_r = float(radius.min()), float(radius.max())
    width = (hi_r - lo_r) / n
    k = np.minimum(((radius - lo_r) / width).astype(np.int64), n - 1) if width > 0 else \
        np.zeros(len(radius), dtype=np.int64)
    low = np.array([radius[k == b].min() if (k == b).any() else lo_r + b * width
                    for b in range(n)])
    high = np.array([radius[k == b].max() if (k == b).any() else lo_r + b * width
                     for b in range(n)])
    return k, low, high


def pair_bins(radius, n):
    """``(types (0-based), r_pair, error)`` of ``n`` equal bins. A type pair's ``R_ij`` ranges
    over ``[R(lo_a, lo_b), R(hi_a, hi_b)]`` (R_ij grows with each radius); the harmonic mean
    of the ends makes the largest relative error at both ends equal,
    ``(R_hi - R_lo)/(R_hi + R_lo)``."""
    k, low, high = _bins(radius, n)
    r_lo = low[:, None] * low[None, :] / (low[:, None] + low[None, :])
    r_hi = high[:, None] * high[None, :] / (high[:, None] + high[None, :])
    return k, _harmonic(r_lo, r_hi), float(((r_hi - r_lo) / (r_hi + r_lo)).max())


def wall_bins(radius, n):
    """``(groups (0-based), r_wall, error)`` of ``n`` equal bins against a wall
    (``R_ij = R_i``): the harmonic mean of each bin's ends, error ``(hi - lo)/(hi + lo)``."""
    k, low, high = _bins(radius, n)
    return k, _harmonic(low, high), float(((high - low) / (high + low)).max())


def max_groups(n_walls, frictional):
    """The most wall groups a run of ``n_walls`` walls may have: every wall fix of a group
    sends :data:`WALL_COLUMNS` (and 3 of tangential history when frictional) with each atom
    that changes rank, and LAMMPS' exchange buffer has room for about
    :data:`EXCHANGE_BUDGET` of them (docs/lammps.md, "Walls under MPI")."""
    per_fix = len(WALL_COLUMNS) + (3 if frictional else 0)
    return max(1, min(MAX_GROUPS, EXCHANGE_BUDGET // (per_fix * max(1, n_walls))))


def binning(scene, radius):
    """The fewest wall groups whose Hooke wall stiffnesses are within
    ``engine.wall_stiffness_tolerance``, then the fewest types nesting in them whose pair
    stiffnesses are within ``engine.stiffness_tolerance`` (one of each for Hertz, exact); a
    :class:`DeckError` naming the key when the limits (:func:`max_groups`,
    :data:`MAX_TYPES`) do not reach it."""
    radius = np.asarray(radius, dtype=float)
    if scene.contact.alpha == 1.5:
        one = np.ones(1)
        return Binning(np.ones(len(radius), dtype=np.int64), np.ones((1, 1)),
                       np.zeros(1, dtype=np.int64), one, 0.0, 0.0)
    tol = scene.engine.wall_stiffness_tolerance
    g_max = max_groups(len(scene.wall_labels), scene.frictional)
    for g in range(1, g_max + 1):
        groups, r_wall, wall_error = wall_bins(radius, g)
        if wall_error <= tol:
            break
    else:
        raise DeckError(
            f"scene key 'engine.wall_stiffness_tolerance' = {tol:g} is not allowed for this Hooke "
            f"scene on LAMMPS: its wall stiffness kn R_i takes one value per group of radii, "
            f"and the {g_max} groups {len(scene.wall_labels)} walls allow give an error of up "
            f"to {wall_error:.3g}; allow at least {math.ceil(wall_error * 1e4) / 1e4:g}, or use "
            "the Hertz law (contact.alpha: 1.5), which LAMMPS has exactly")
    tol = scene.engine.stiffness_tolerance
    for m in range(1, MAX_TYPES // g + 1):
        types, r_pair, pair_error = pair_bins(radius, g * m)
        if pair_error <= tol:
            break
    else:
        raise DeckError(
            f"scene key 'engine.stiffness_tolerance' = {tol:g} is not allowed for this Hooke "
            f"scene on LAMMPS: {g * m} atom types give a pair stiffness error of up to "
            f"{pair_error:.3g}; allow at least {math.ceil(pair_error * 1e4) / 1e4:g}")
    return Binning(types + 1, r_pair, np.arange(g * m) // m, r_wall, pair_error, wall_error)


def _law(hertz, k_normal, c, mu):
    """The model words of ``pair_coeff`` or ``fix wall/gran granular`` of one contact kind."""
    normal = f"hertz {c.kn:.17g} {c.gamma_n:.17g}" if hertz else \
        f"hooke {k_normal:.17g} {c.gamma_n:.17g}"
    if mu > 0:
        xt = c.gamma_t / c.gamma_n if c.gamma_n > 0 else 0.0
        tangential = f"tangential mindlin {c.kt:.17g} {xt:.17g} {mu:.17g}"
    else:
        tangential = "tangential linear_nohistory 0.0 0.0"
    return f"{normal} damping mass_velocity {tangential}"


def _check_damping(scene):
    c = pair_coefficients(scene)
    if c.gamma_n <= 0 and c.gamma_t > 0 and c.mu > 0:
        raise DeckError(f"scene key 'contact.damping_tangential' = {c.gamma_t:g} is not allowed "
                        "with contact.damping_normal = 0 on engine.name = lammps: LAMMPS "
                        "scales the tangential dashpot from the normal one")


@dataclass(frozen=True)
class Deck:
    """The commands of a LAMMPS run of ``scene`` and what the reader needs to know of it."""

    setup: list          # commands up to (not including) the first run
    binning: Binning
    walls: tuple         # the labels of the walls the run has, in WALL_LABELS order
    dumps: dict          # "atoms", "pairs" -> a write_dump command, its file as {path}

    @property
    def text(self):
        return "\n".join(self.setup) + "\n"

    def dump(self, kind, path):
        """The ``write_dump`` command of the ``kind`` ("atoms" or "pairs") the reader takes,
        into ``path``."""
        return write_dump(self.dumps[kind], path)


def write_dump(template, path):
    """A :attr:`Deck.dumps` template with its file ``path``."""
    return template.replace("{path}", path)


def data_file(state, binning, lower, upper):
    """A LAMMPS data file (``atom_style sphere``) of a state dict: ids are rows + 1."""
    r, m = state["radius"], state["mass"]
    pos, vel, om = state["position"], state["velocity"], state["angular_velocity"]
    rho = m / (4.0 / 3.0 * math.pi * r ** 3)
    out = ["granular state (granular.lammps.deck)", "", f"{len(r)} atoms",
           f"{binning.n} atom types", ""]
    out += [f"{lower[a]:.17g} {upper[a]:.17g} {x}lo {x}hi" for a, x in enumerate("xyz")]
    out += ["", "Atoms # sphere", ""]
    out += [f"{k + 1} {binning.types[k]} {2 * r[k]:.17g} {rho[k]:.17g} {pos[k, 0]:.17g} "
            f"{pos[k, 1]:.17g} {pos[k, 2]:.17g}" for k in range(len(r))]
    out += ["", "Velocities", ""]
    out += [f"{k + 1} {vel[k, 0]:.17g} {vel[k, 1]:.17g} {vel[k, 2]:.17g} {om[k, 0]:.17g} "
            f"{om[k, 1]:.17g} {om[k, 2]:.17g}" for k in range(len(r))]
    return "\n".join(out) + "\n"


def box(state):
    """LAMMPS box bounds (m) of a state: its walls, or the particles' extent where a side is
    open, padded by a diameter (the box shrink-wraps as the particles move)."""
    pos, r = state["position"], state["radius"]
    wpos = dict(zip(state["wall_labels"], state["wall_position"]))
    pad = 2.0 * float(r.max())
    lower, upper = np.empty(3), np.empty(3)
    for a, x in enumerate("xyz"):
        lo = wpos.get(f"{x}_min", float((pos[:, a] - r).min()))
        hi = wpos.get(f"{x}_max", float((pos[:, a] + r).max()))
        lower[a] = min(lo, float((pos[:, a] - r).min())) - pad
        upper[a] = max(hi, float((pos[:, a] + r).max())) + pad
    return lower, upper


def build(scene, state, dt, moving=None, datafile="state.data", restart=None, at=(0, 0.0)):
    """The :class:`Deck` of ``scene`` from ``state`` (a state dict) at time step ``dt`` (s).
    ``moving``: ``(label, start position (m), velocity (m/s))`` of a wall driven at constant
    velocity (the compaction's), or None. ``restart``: a LAMMPS restart file of the state
    (the end of a lammps settle) to start from instead of the data file: it carries the
    contacts' tangential histories, which a data file cannot; the walls keep their fix ids,
    so theirs carry over too. ``at``: ``(step, time (s))`` the restart's run goes on from
    (a checkpoint's; 0 for a new stage)."""
    _check_damping(scene)
    hertz = scene.contact.alpha == 1.5
    b = binning(scene, state["radius"])
    walls = tuple(lb for lb in WALL_LABELS if lb in state["wall_labels"] or
                  (moving is not None and lb == moving[0]))
    skin = scene.integrator.skin if scene.integrator.skin is not None else \
        0.3 * float(state["radius"].max())
    pc = pair_coefficients(scene)
    if restart is None:
        cmd = ["units si", "atom_style sphere", "atom_modify map array", "boundary m m m",
               "newton off", "comm_modify vel yes", f"read_data {datafile}"]
    else:
        cmd = [f"read_restart {restart}", f"reset_timestep {at[0]} time {at[1]:.17g}",
               "comm_modify vel yes"]
    # the pair style again after a restart too: LAMMPS 2025 restores its coefficients but not
    # its cutoffs (no ghost atoms, pairs missed); the histories stay with the atoms
    cmd += [f"neighbor {skin:.17g} bin", "neigh_modify delay 0 every 1 check yes",
            "pair_style granular"]
    for i in range(b.n):
        for j in range(i, b.n):
            cmd.append(f"pair_coeff {i + 1} {j + 1} "
                       + _law(hertz, pc.kn * b.r_pair[i, j], pc, pc.mu))
    g = np.array(scene.gravity, dtype=float)
    gmag = float(np.linalg.norm(g))
    if gmag > 0:
        gx, gy, gz = g / gmag
        cmd.append(f"fix gravity all gravity {gmag:.17g} vector {gx:.17g} {gy:.17g} {gz:.17g}")
    groups = ["all"] if b.groups == 1 else [f"g{k + 1}" for k in range(b.groups)]
    if b.groups > 1 and restart is None:      # (a restart file has its groups)
        for k in range(b.groups):
            members = np.flatnonzero(b.group_of == k) + 1
            cmd.append(f"group g{k + 1} type {members[0]}:{members[-1]}")
    wpos = dict(zip(state["wall_labels"], state["wall_position"]))
    for lb in walls:
        wc = wall_coefficients(scene, lb)
        axis, lowside = lb[0], lb.endswith("min")
        ids = []
        for k, grp in enumerate(groups):
            fid = lb if b.groups == 1 else f"{lb}_{k + 1}"
            ids.append(fid)
            law = _law(hertz, wc.kn * b.r_wall[k], wc, wc.mu)
            if moving is not None and lb == moving[0]:
                if k == 0:
                    start, vel = moving[1], moving[2]
                    normal = {True: 1, False: -1}[lowside]
                    nvec = " ".join(str(normal if a == axis else 0) for a in "xyz")
                    point = " ".join(f"{start:.17g}" if a == axis else "0" for a in "xyz")
                    disp = " ".join(f"v_{lb}_move" if a == axis else "NULL" for a in "xyz")
                    cmd += [f"variable {lb}_move equal {vel:.17g}*time",
                            f"region {lb}_plane plane {point} {nvec} side in units box "
                            f"move {disp}"]
                cmd.append(f"fix {fid} {grp} wall/gran/region granular {law} region "
                           f"{lb}_plane contacts")
            else:
                where = f"{wpos[lb]:.17g} NULL" if lowside else f"NULL {wpos[lb]:.17g}"
                cmd.append(f"fix {fid} {grp} wall/gran granular {law} {axis}plane {where} "
                           "contacts")
        for c in range(1, len(WALL_COLUMNS) + 1):
            cmd.append(f"variable {lb}_{c} atom " + "+".join(f"f_{f}[{c}]" for f in ids))
    cmd += ["fix integrate all nve/sphere", f"timestep {dt:.17g}",
            "compute erot all erotate/sphere", "thermo_style custom step time ke c_erot",
            "thermo_modify lost error norm no flush yes", "thermo 0", *PAIR_COMPUTES]
    wall_cols = " ".join(f"v_{lb}_{c}" for lb in walls for c in range(1, 9))
    atoms = ("write_dump all custom {path} " + " ".join(ATOM_COLUMNS) + f" {wall_cols} modify "
             "sort id format float %.16g")
    pairs = ("write_dump all local {path} " + " ".join(PAIR_COLUMNS)
             + " modify format float %.16g")
    return Deck(cmd, b, walls, {"atoms": atoms, "pairs": pairs})
