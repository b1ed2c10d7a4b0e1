"""The one reader of LAMMPS dumps: text or gzip ``custom`` atom dumps and ``local`` pair dumps
as this project's state dicts (:meth:`granular.engine.engine.Engine.full_state`), for the
lammps engine's own runs (:mod:`granular.lammps.runs`) and for imports of runs made elsewhere
(:mod:`granular.lammps.imports`).

Units: SI (``units si``). Signs as :mod:`granular.engine.contact`: ``contact_force`` is the
force on ``contact_first`` from ``contact_second``, with ``first < second`` for a pair and
``second = -1 - w`` for wall ``w`` of :data:`granular.model.scene.WALL_LABELS`; the pair's
normal ``n`` points from second to first and its contact point is ``x_1 - (R_1 - h/2) n``.
Atom ids become rows in increasing id order.

What a dump must have (docs/lammps.md gives the lines to paste into a deck):

- atoms (``dump custom``): ``id x y z vx vy vz omegax omegay omegaz radius mass``, and per wall
  the eight columns of its ``fix wall/gran ... contacts`` as ``f_<wall>[1..8]`` (or the
  engine's own sums ``v_<wall>_1..8``): contact flag, the wall's force on the particle,
  contact point, radius;
- pairs (``dump local``): ``c_pr[1] c_pr[2]`` (``compute property/local patom1 patom2``) and
  ``c_pl[1..15]`` (``compute pair/local dist dx dy dz force fx fy fz p1 p2 p3 p4 p10 p11
  p12``): ``fx fy fz`` is the normal force and ``p1 p2 p3`` the tangential force on
  ``patom1``, both recomputed by LAMMPS from the state at the dump (with damping they
  differ from the forces the step applied by about 5e-5, relative).
"""

import glob
import gzip
import os
import re
from dataclasses import dataclass

import numpy as np

from ..model.scene import WALL_LABELS

PAIR_RECIPE = ("compute pl all pair/local dist dx dy dz force fx fy fz p1 p2 p3 p4 p10 p11 p12 "
               "cutoff radius\ncompute pr all property/local patom1 patom2 cutoff radius\n"
               "dump dl all local N pairs.*.dump index c_pr[1] c_pr[2] c_pl[*]\n"
               "dump_modify dl format float %.16g")
ATOM_RECIPE = ("dump da all custom N atoms.*.dump id type x y z vx vy vz omegax omegay omegaz "
               "radius mass fx fy fz f_<wall>[*] ...\ndump_modify da format float %.16g sort id "
               "time yes")
ATOMS_NEEDED = ("id", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius",
                "mass")
PAIRS_NEEDED = ("c_pr[1]", "c_pr[2]") + tuple(f"c_pl[{k}]" for k in range(1, 16))
_DIST, _NORMAL, _TANGENT = 0, slice(5, 8), slice(8, 11)   # in c_pl[1..15]


class DumpError(ValueError):
    """A dump that cannot be read as this project's state: the message names the file, what
    is missing or inconsistent, and the LAMMPS command that writes it."""


@dataclass
class Frame:
    """One snapshot of a dump file: its ``path``, ``step``, ``time`` (s, None when the dump
    has no ``ITEM: TIME``), ``box`` (3, 2) bounds (m) and ``columns`` name -> array."""

    path: str
    step: int
    time: float | None
    box: np.ndarray
    columns: dict

    def column(self, name, recipe):
        try:
            return self.columns[name]
        except KeyError:
            raise DumpError(f"{self.path}: no column {name!r} (it has "
                            f"{' '.join(self.columns) or 'none'}); the dump is written by:\n"
                            f"{recipe}") from None


def _open(path):
    with open(path, "rb") as fh:
        gz = fh.read(2) == b"\x1f\x8b"
    return gzip.open(path, "rt") if gz else open(path)


def frames(path):
    """Every :class:`Frame` of the LAMMPS dump file ``path`` (text, or gzip by its magic
    bytes), in file order."""
    out = []
    try:
        with _open(path) as fh:
            lines = fh.read().splitlines()
    except (OSError, EOFError, UnicodeDecodeError) as exc:
        raise DumpError(f"{path}: cannot be read as a LAMMPS dump: {exc}") from None
    k, n_lines = 0, len(lines)
    while k < n_lines:
        if not lines[k].strip():
            k += 1
            continue
        step, time, box, count, names = None, None, np.zeros((3, 2)), None, None
        while k < n_lines and lines[k].startswith("ITEM:"):
            item = lines[k][5:].strip()
            if item == "TIMESTEP":
                step = int(lines[k + 1])
                k += 2
            elif item == "TIME":
                time = float(lines[k + 1])
                k += 2
            elif item.startswith("NUMBER OF"):
                count = int(lines[k + 1])
                k += 2
            elif item.startswith("BOX BOUNDS"):
                box = np.array([[float(v) for v in lines[k + 1 + a].split()[:2]]
                                for a in range(3)])
                k += 4
            elif item.startswith(("ATOMS", "ENTRIES")):
                names = item.split()[1:]
                k += 1
                break
            else:
                k += 1
        if step is None or count is None or names is None:
            raise DumpError(f"{path}: not a LAMMPS custom or local dump (line {k + 1}: "
                            f"{lines[k][:80] if k < n_lines else 'end of file'!r})")
        rows = lines[k:k + count]
        if len(rows) < count:
            raise DumpError(f"{path}: step {step} announces {count} rows but has {len(rows)}: "
                            "the file is cut short")
        data = np.loadtxt(rows, ndmin=2) if count else np.zeros((0, len(names)))
        if data.shape[1] != len(names):
            raise DumpError(f"{path}: step {step} has {data.shape[1]} values a row for "
                            f"{len(names)} column names")
        out.append(Frame(path, step, time, box, {nm: data[:, j] for j, nm in enumerate(names)}))
        k += count
    if not out:
        raise DumpError(f"{path}: empty, no dump in it")
    return out


def paths_of(pattern):
    """The files of ``pattern``: one file, a glob of a series such as ``atoms.*.dump``, or a
    list of files."""
    if not isinstance(pattern, str):
        return list(pattern)
    return sorted(glob.glob(pattern)) if any(c in pattern for c in "*?[") else [pattern]


def series(pattern):
    """The frames of ``pattern`` (:func:`paths_of`), sorted by step; a step given twice is
    refused."""
    paths = paths_of(pattern)
    if not paths:
        raise DumpError(f"{pattern}: no file matches")
    out = [f for p in paths for f in frames(p)]
    out.sort(key=lambda f: f.step)
    steps = [f.step for f in out]
    dup = sorted({s for s in steps if steps.count(s) > 1})
    if dup:
        raise DumpError(f"{pattern}: step {dup[0]} appears in more than one frame")
    return out


def _wall_columns(frame, label):
    """The eight columns of wall ``label``'s contacts, or None when the dump has none."""
    for names in ([f"f_{label}[{c}]" for c in range(1, 9)],
                  [f"v_{label}_{c}" for c in range(1, 9)]):
        if all(n in frame.columns for n in names):
            return np.stack([frame.columns[n] for n in names], axis=1)
    if any(n.startswith((f"f_{label}[", f"v_{label}_")) for n in frame.columns):
        raise DumpError(f"{frame.path}: wall {label!r} has only some of its eight contact "
                        f"columns; the dump is written by:\nfix {label} all wall/gran ... "
                        f"contacts\n{ATOM_RECIPE.replace('<wall>', label)}")
    return None


@dataclass(frozen=True)
class Law:
    """The tangential law's constants the reader needs to rebuild the tangential history
    ``xi`` from a tangential force: ``kt`` (Pa) and ``gamma_t`` (1/s) between particles and
    for each wall (dicts by label); None rebuilds no history (``xi = 0``)."""

    kt: float
    gamma_t: float
    wall_kt: dict
    wall_gamma_t: dict


def _xi(ft, vtr, m_ij, r_ij, h, kt, gamma_t):
    """The tangential displacement (m) behind LAMMPS' Mindlin force ``ft`` (N):
    ``ft = -kt sqrt(R_ij h) xi - gamma_t m_ij v_t``, which holds sliding too (LAMMPS sets the
    history so that it does)."""
    k = kt * np.sqrt(np.clip(r_ij * h, 0.0, None))[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = -(ft + gamma_t * m_ij[:, None] * vtr) / k
    return np.where(k > 0, xi, 0.0)


def state(atoms, pairs, walls, law=None, time=None):
    """The state dict of an atom :class:`Frame` and a pair :class:`Frame` of one step.

    ``walls``: ``{label: position (m)}`` of the run's walls; a wall with dump columns gives its
    contacts, the wall force and, where it has contacts, its position (a moving wall's; a wall
    given at NaN is kept only then). ``law`` (:class:`Law`) rebuilds the tangential history;
    ``time`` (s) overrides the frame's. Atoms and pairs of different steps, or pairs naming an
    atom the atom dump lacks, are refused."""
    if atoms.step != pairs.step:
        raise DumpError(f"{pairs.path}: step {pairs.step}, but the atoms of {atoms.path} are at "
                        f"step {atoms.step}: give the two dumps of one step")
    col = {n: atoms.column(n, ATOM_RECIPE) for n in ATOMS_NEEDED}
    order = np.argsort(col["id"], kind="stable")
    ids = col["id"][order].astype(np.int64)
    if len(np.unique(ids)) != len(ids):
        raise DumpError(f"{atoms.path}: atom ids repeat")
    pos = np.stack([col[c][order] for c in "xyz"], axis=1)
    vel = np.stack([col[c][order] for c in ("vx", "vy", "vz")], axis=1)
    om = np.stack([col[c][order] for c in ("omegax", "omegay", "omegaz")], axis=1)
    radius, mass = col["radius"][order], col["mass"][order]

    pc = {n: pairs.column(n, PAIR_RECIPE) for n in PAIRS_NEEDED}
    a1, a2 = pc["c_pr[1]"].astype(np.int64), pc["c_pr[2]"].astype(np.int64)
    i, j = np.searchsorted(ids, a1), np.searchsorted(ids, a2)
    bad = (i >= len(ids)) | (j >= len(ids))
    bad |= (ids[np.minimum(i, len(ids) - 1)] != a1) | (ids[np.minimum(j, len(ids) - 1)] != a2)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise DumpError(f"{pairs.path}: pair ({a1[k]}, {a2[k]}) names an atom that "
                        f"{atoms.path} does not have: the dumps are of different runs")
    pl = np.stack([pc[f"c_pl[{k}]"] for k in range(1, 16)], axis=1)
    dist = pl[:, _DIST]
    h = radius[i] + radius[j] - dist
    touch = h > 0
    i, j, h, pl = i[touch], j[touch], h[touch], pl[touch]
    f1 = pl[:, _NORMAL] + pl[:, _TANGENT]          # on patom1
    swap = i > j
    first, second = np.where(swap, j, i), np.where(swap, i, j)
    force = np.where(swap[:, None], -f1, f1)
    d = pos[first] - pos[second]
    n = d / np.linalg.norm(d, axis=1)[:, None]
    point = pos[first] - (radius[first] - 0.5 * h)[:, None] * n
    xi = np.zeros_like(force)
    if law is not None:
        ft = np.where(swap[:, None], -pl[:, _TANGENT], pl[:, _TANGENT])
        vr = vel[first] - vel[second]
        vt = vr - np.einsum("ij,ij->i", vr, n)[:, None] * n
        wr = radius[first, None] * om[first] + radius[second, None] * om[second]
        r_ij = radius[first] * radius[second] / (radius[first] + radius[second])
        m_ij = mass[first] * mass[second] / (mass[first] + mass[second])
        xi = _xi(ft, vt - np.cross(wr, n), m_ij, r_ij, h, law.kt, law.gamma_t)

    labels = [lb for lb in WALL_LABELS if lb in walls]
    wall_force = np.zeros((len(WALL_LABELS), 3))
    rows = [(first, second, force, point, xi)]
    for lb in labels:
        cols = _wall_columns(atoms, lb)
        if cols is None:
            continue
        cols = cols[order]
        on = np.flatnonzero(cols[:, 0] > 0)
        w = WALL_LABELS.index(lb)
        if len(on):           # where the wall is, from its contacts (a moving wall's too)
            walls = {**walls, lb: float(np.median(cols[on, 4 + "xyz".index(lb[0])]))}
        fw = cols[on, 1:4]
        wall_force[w] = -fw.sum(axis=0)
        xw = np.zeros_like(fw)
        if law is not None and law.wall_kt.get(lb):
            nw = np.zeros(3)
            nw["xyz".index(lb[0])] = 1.0 if lb.endswith("min") else -1.0
            hw = radius[on] - np.abs(pos[on, "xyz".index(lb[0])] - walls[lb])
            vr = vel[on]
            vt = vr - (vr @ nw)[:, None] * nw
            xw = _xi(fw - (fw @ nw)[:, None] * nw, vt - np.cross(radius[on, None] * om[on], nw),
                     mass[on], radius[on], hw, law.wall_kt[lb], law.wall_gamma_t[lb])
        rows.append((on, np.full(len(on), -1 - w), fw, cols[on, 4:7], xw))
    labels = [lb for lb in labels if np.isfinite(walls[lb])]   # (a wall placed by its contacts)
    t = time if time is not None else (atoms.time if atoms.time is not None else 0.0)
    return dict(
        time=float(t), step=int(atoms.step), position=pos, velocity=vel, angular_velocity=om,
        radius=radius, mass=mass, wall_labels=labels,
        wall_position=np.array([walls[lb] for lb in labels], dtype=float),
        wall_velocity=np.zeros((len(labels), 3)),
        contact_first=np.concatenate([r[0] for r in rows]).astype(np.int64),
        contact_second=np.concatenate([r[1] for r in rows]).astype(np.int64),
        contact_force=np.concatenate([r[2] for r in rows]),
        contact_point=np.concatenate([r[3] for r in rows]),
        tangential_displacement=np.concatenate([r[4] for r in rows]), wall_force=wall_force)


def step_of(path):
    """The step number in a dump file name such as ``atoms.1200.dump``, else None."""
    m = re.search(r"\.(\d+)\.[^.]+(\.gz)?$", os.path.basename(path))
    return int(m.group(1)) if m else None
