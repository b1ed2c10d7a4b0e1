"""Runs made elsewhere, read into this project's datasets: LAMMPS and LIGGGHTS 3.8 dumps as a
state (``settled.nc``'s variables) or, for a series, a compaction (Eq. 1 and Eq. 2 over time).

Units: SI (both codes' ``units si``). Signs as :mod:`granular.lammps.dumps`.

LAMMPS dumps are those of the recipe in :mod:`granular.lammps.dumps` (and docs/lammps.md).

LIGGGHTS 3.8 has no ``compute pair/local`` of granular pairs; its ``compute pair/gran/local``
writes its values in the order of its source (compute_pair_gran_local.cpp), whatever order
the keywords are given in: ``pos`` (x_i, x_j: 6), ``vel`` (6), ``id`` (id_i, id_j, a periodic
flag: 3), ``force`` (the force on i: 3), ``force_normal``, ``force_tangential``, ``torque``,
``history``, ``contactArea``, ``delta``. The recipe asks for ``pos id force`` (12 columns).
Its primitive walls (``fix wall/gran ... primitive``) report only the sum of each wall's
force on each atom (``store_force yes``, a ``fix property/atom`` of id ``force_<wall>``:
``f_force_<wall>[1..3]``); the contact is rebuilt as one
contact of that force at the foot of the perpendicular on the wall's plane, where this
project's own wall contact acts (docs/physics.md, "Wall contact point"): exact for a sphere
against a plane, which it touches at one point.
"""

import numpy as np

from ..analysis import stress
from ..model.scene import WALL_LABELS
from . import dumps

LIGGGHTS_PAIR_RECIPE = (
    "compute pgl all pair/gran/local pos id force\n"
    "dump dl all local N pairs.*.dump " + " ".join(f"c_pgl[{k}]" for k in range(1, 13)) + "\n"
    "dump_modify dl format %.16g")
LIGGGHTS_ATOM_RECIPE = (
    "fix <wall> all wall/gran model hooke tangential history primitive type 2 zplane 0.0 "
    "store_force yes\n"
    "dump da all custom N atoms.*.dump id type x y z vx vy vz omegax omegay omegaz radius mass "
    "fx fy fz f_force_<wall>[1] f_force_<wall>[2] f_force_<wall>[3] ...\n"
    "dump_modify da sort id format %.16g")

KINDS = ("lammps", "liggghts")


def _liggghts_pairs(frame):
    """A LIGGGHTS ``pair/gran/local`` frame (``pos id force``) as the LAMMPS pair columns the
    reader takes (:data:`granular.lammps.dumps.PAIRS_NEEDED`), after checking its positions
    against nothing (the caller checks them against the atoms)."""
    names = [n for n in frame.columns if n.startswith("c_")]
    if len(names) != 12:
        raise dumps.DumpError(
            f"{frame.path}: {len(names)} compute columns ({' '.join(names) or 'none'}), but a "
            "LIGGGHTS pair dump of 'pos id force' has 12; the dump is written by:\n"
            + LIGGGHTS_PAIR_RECIPE)
    v = np.stack([frame.columns[n] for n in names], axis=1)
    xi, xj, ids, f = v[:, 0:3], v[:, 3:6], v[:, 6:8], v[:, 9:12]
    d = xi - xj
    dist = np.linalg.norm(d, axis=1)
    n = d / dist[:, None]
    fn = np.einsum("ij,ij->i", f, n)[:, None] * n
    cols = {"c_pr[1]": ids[:, 0], "c_pr[2]": ids[:, 1], "c_pl[1]": dist}
    parts = [d, np.linalg.norm(fn, axis=1)[:, None], fn, f - fn,
             np.zeros((len(f), 1)), d]
    for k, c in enumerate(np.concatenate(parts, axis=1).T, start=2):
        cols[f"c_pl[{k}]"] = c
    return dumps.Frame(frame.path, frame.step, frame.time, frame.box, cols), xi


def _liggghts_walls(frame, walls, radius_col="radius"):
    """The eight-column wall contacts of the LAMMPS recipe from LIGGGHTS' ``store_force``
    sums: a contact wherever the force is not zero, at the foot of the perpendicular."""
    out = dict(frame.columns)
    for lb, position in walls.items():
        names = [f"f_force_{lb}[{c}]" for c in (1, 2, 3)]
        if not all(n in frame.columns for n in names):
            continue
        f = np.stack([frame.columns[n] for n in names], axis=1)
        on = (f != 0).any(axis=1)
        point = np.stack([frame.columns[c] for c in "xyz"], axis=1).copy()
        point[:, "xyz".index(lb[0])] = position
        cols = [on.astype(float), f[:, 0], f[:, 1], f[:, 2], *point.T, frame.columns[radius_col]]
        for c, values in enumerate(cols, start=1):
            out[f"v_{lb}_{c}"] = np.where(on, values, 0.0) if c > 1 else values
    return dumps.Frame(frame.path, frame.step, frame.time, frame.box, out)


def state(kind, atoms, pairs, walls, law=None, dt=None):
    """The state dict of one atom :class:`~granular.lammps.dumps.Frame` and one pair frame of
    a ``kind`` ("lammps" or "liggghts") run; ``walls`` ``{label: position (m)}``; ``dt`` (s)
    gives the time of a dump without ``ITEM: TIME``."""
    if kind not in KINDS:
        raise ValueError(f"import kind {kind!r} is not allowed: one of {', '.join(KINDS)}")
    time = atoms.time if atoms.time is not None else (atoms.step * dt if dt else 0.0)
    if kind == "liggghts":
        pairs, xi = _liggghts_pairs(pairs)
        atoms = _liggghts_walls(atoms, walls)
        _check_positions(atoms, pairs, xi)
    return dumps.state(atoms, pairs, walls, law, time=time)


def _check_positions(atoms, pairs, xi):
    """Refuse pair rows whose first position is not the atom dump's position of that id."""
    ids = atoms.column("id", LIGGGHTS_ATOM_RECIPE).astype(np.int64)
    pos = np.stack([atoms.column(c, LIGGGHTS_ATOM_RECIPE) for c in "xyz"], axis=1)
    row = {int(i): k for k, i in enumerate(ids)}
    first = pairs.columns["c_pr[1]"].astype(np.int64)
    missing = [i for i in first if int(i) not in row]
    if missing:
        raise dumps.DumpError(f"{pairs.path}: pair atom {missing[0]} is not in {atoms.path}: "
                              "the dumps are of different runs")
    gap = np.abs(pos[[row[int(i)] for i in first]] - xi).max() if len(first) else 0.0
    scale = float(np.abs(pos).max()) or 1.0
    if gap > 1e-9 * scale + 1e-12:
        raise dumps.DumpError(f"{pairs.path}: its pair positions differ from the atoms of "
                              f"{atoms.path} by up to {gap:.3g} m: the two dumps are not of one "
                              "step")


def series(kind, atoms_pattern, pairs_pattern, walls, law=None, dt=None):
    """The state dicts of a series of dumps (one file each or globs), matched by step."""
    a, p = dumps.series(atoms_pattern), dumps.series(pairs_pattern)
    sa, sp = [f.step for f in a], [f.step for f in p]
    if sa != sp:
        only = sorted(set(sa) ^ set(sp))
        raise dumps.DumpError(f"{atoms_pattern} and {pairs_pattern} hold different steps (step "
                              f"{only[0]} is in one only): give the atoms and pairs of the "
                              "same steps")
    return [state(kind, fa, fp, walls, law, dt) for fa, fp in zip(a, p)]


def kinetic_energy(s, rotation=True):
    """Kinetic energy (J) of a state: translation and (with ``rotation``) rotation of solid
    spheres."""
    v, w, m, r = s["velocity"], s["angular_velocity"], s["mass"], s["radius"]
    spin = np.dot(0.4 * m * r * r, (w * w).sum(axis=1)) if rotation else 0.0
    return 0.5 * float(np.dot(m, (v * v).sum(axis=1)) + spin)


def compaction_rows(states):
    """Per state: the wall forces (6, 3), wall positions (6, NaN where absent), the box bounds
    and Eq. 1 over the box (:mod:`granular.analysis.stress`), and the kinetic energy, as
    arrays over the states (the columns of ``compaction.nc``)."""
    rows = {k: [] for k in ("wall_force", "wall_position", "lower", "upper", "eq1", "ke")}
    for f in states:
        lower, upper = stress.box_bounds(f)
        pos = np.full(len(WALL_LABELS), np.nan)
        for lb, x in zip(f["wall_labels"], f["wall_position"]):
            pos[WALL_LABELS.index(lb)] = x
        for k, v in (("wall_force", f["wall_force"]), ("wall_position", pos), ("lower", lower),
                     ("upper", upper), ("eq1", stress.eq1(f, float(np.prod(upper - lower)))),
                     ("ke", kinetic_energy(f))):
            rows[k].append(v)
    return {k: np.array(v) for k, v in rows.items()}
