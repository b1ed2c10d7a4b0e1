"""Other codes' runs into this project's datasets (granular.lammps.dumps, .imports,
granular.pipeline.imported): a LAMMPS run made here and LIGGGHTS 3.8's dumps committed with
the deck that made them (tests/data/liggghts) give states whose forces balance every
particle, whose Eq. 1 is the direct sum over the dump's columns, and whose pair terms are
LAMMPS' own virial; bad dumps are refused naming the file, the column and the command."""

import gzip
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from granular.analysis import stress
from granular.cli import main
from granular.io import datasets
from granular.lammps import deck, dumps, imports
from granular.lammps.runs import law
from granular.model import generate
from granular.model.scene import Scene
from granular.pipeline import postprocess

# isort: off
from mpi4py import MPI  # noqa: F401  (before lammps: its wheel finds libmpi through it)
import lammps
# isort: on

LIGGGHTS = Path(__file__).resolve().parents[1] / "data" / "liggghts"
LIGGGHTS_WALLS = {"x_min": 0.0, "x_max": 0.3, "y_min": 0.0, "y_max": 0.3, "z_min": 0.0}
LIGGGHTS_SCENE = {"box": {"upper": [0.3, 0.3, None]}, "contact": {"friction": 0.3}}


def net_contact_force(s):
    """Each particle's sum of contact forces (N) of a state dict."""
    f = np.zeros_like(s["position"])
    pair = s["contact_second"] >= 0
    np.add.at(f, s["contact_first"], s["contact_force"])
    np.add.at(f, s["contact_second"][pair], -s["contact_force"][pair])
    return f


def liggghts_state():
    a = dumps.frames(str(LIGGGHTS / "atoms.dump"))[0]
    p = dumps.frames(str(LIGGGHTS / "pairs.dump"))[0]
    return imports.state("liggghts", a, p, LIGGGHTS_WALLS, dt=5e-5), a, p


def test_a_liggghts_state_balances_every_particle_as_liggghts_did():
    """LIGGGHTS' pair forces and its walls' stored forces, with gravity, give every atom's
    own force (fx fy fz of the dump): its pair/gran/local holds the forces it applied."""
    s, a, _ = liggghts_state()
    f = net_contact_force(s)
    f[:, 2] -= 9.81 * s["mass"]
    dumped = np.stack([a.columns[c] for c in ("fx", "fy", "fz")], axis=1)
    np.testing.assert_allclose(f, dumped, rtol=0, atol=1e-12 * np.abs(dumped).max())
    assert (s["contact_second"] >= 0).sum() > 40 and (s["contact_second"] < 0).sum() > 20
    # the floor carries the weight less what the side walls' friction holds
    assert 0.9 < -s["wall_force"][4, 2] / (9.81 * s["mass"].sum()) <= 1.0 + 1e-9
    assert s["time"] == pytest.approx(30000 * 5e-5)


def test_eq1_of_an_import_is_the_direct_sum_over_the_dumps_columns():
    """Eq. 1 (times the volume) of the imported state against the sum written out from the
    dump's own columns: -F (x) (x_i - x_j) over its pairs (force on i), F (x) (C - x_i) over
    the walls' contacts at the feet of the perpendiculars."""
    s, a, p = liggghts_state()
    c = np.stack([p.columns[f"c_pgl[{k}]"] for k in range(1, 13)], axis=1)
    direct = -np.einsum("ci,cj->ij", c[:, 9:12], c[:, 0:3] - c[:, 3:6])
    pos = np.stack([a.columns[x] for x in "xyz"], axis=1)
    for lb, x in LIGGGHTS_WALLS.items():
        f = np.stack([a.columns[f"f_force_{lb}[{k}]"] for k in (1, 2, 3)], axis=1)
        lever = np.zeros_like(pos)
        ax = "xyz".index(lb[0])
        lever[:, ax] = x - pos[:, ax]
        direct += np.einsum("ci,cj->ij", f, lever)
    np.testing.assert_allclose(stress.eq1(s, 1.0), direct, rtol=1e-12, atol=1e-15)


def test_granular_import_writes_a_state_the_analysis_takes(tmp_path):
    scene = tmp_path / "scene.yaml"
    scene.write_text("box: {upper: [0.3, 0.3, null]}\ncontact: {friction: 0.3}\n")
    out = tmp_path / "imported.nc"
    assert main(["import", "liggghts", "--atoms", str(LIGGGHTS / "atoms.dump"), "--pairs",
                 str(LIGGGHTS / "pairs.dump"), "--scene", str(scene), "--out", str(out),
                 "--dt", "5e-5"]) == 0
    ds = datasets.open_dataset(out, "settle")
    assert ds.attrs["imported_from"] == "liggghts" and '"files"' in ds.attrs["parameters"]
    postprocess.run_spheres(out, tmp_path / "spheres.nc", spacing=0.1, radius=0.1)
    sph = datasets.open_dataset(tmp_path / "spheres.nc", "spheres")
    assert np.isfinite(sph["stress"].values).any()


def test_a_gzipped_dump_reads_as_the_text(tmp_path):
    for name in ("atoms.dump", "pairs.dump"):
        with open(LIGGGHTS / name, "rb") as src, gzip.open(tmp_path / (name + ".gz"), "wb") as dst:
            shutil.copyfileobj(src, dst)
    a = dumps.frames(str(tmp_path / "atoms.dump.gz"))[0]
    p = dumps.frames(str(tmp_path / "pairs.dump.gz"))[0]
    s = imports.state("liggghts", a, p, LIGGGHTS_WALLS, dt=5e-5)
    ref, _, _ = liggghts_state()
    for k in ("position", "contact_force", "contact_point", "wall_force"):
        assert np.array_equal(s[k], ref[k]), k


def _edited(tmp_path, name, edit):
    text = (LIGGGHTS / name).read_text()
    path = tmp_path / name
    path.write_text(edit(text))
    return str(path)


@pytest.mark.parametrize("name, edit, message", [
    ("atoms.dump", lambda t: t.replace(" omegax", " omx"),
     r"(?s)atoms.dump: no column .omegax.*dump da all custom"),
    ("pairs.dump", lambda t: t.replace(" c_pgl[12]", ""),
     r"pairs.dump: .* values a row for 11 column names"),
    ("atoms.dump", lambda t: t.replace("TIMESTEP\n30000", "TIMESTEP\n29999"),
     r"pairs.dump: step 30000, but the atoms of .*atoms.dump are at step 29999"),
    ("atoms.dump", lambda t: "\n".join(t.splitlines()[:-3]) + "\n",
     r"atoms.dump: step 30000 announces 45 rows but has 42"),
    ("pairs.dump", lambda t: t.replace("\n0.0316", "\n0.0516", 1),
     r"pairs.dump: its pair positions differ from the atoms"),
])
def test_a_bad_dump_is_refused_naming_the_file_and_what_writes_it(tmp_path, name, edit,
                                                                   message):
    files = {n: str(LIGGGHTS / n) for n in ("atoms.dump", "pairs.dump")}
    files[name] = _edited(tmp_path, name, edit)
    with pytest.raises(dumps.DumpError, match=message):
        a, p = dumps.frames(files["atoms.dump"])[0], dumps.frames(files["pairs.dump"])[0]
        imports.state("liggghts", a, p, LIGGGHTS_WALLS, dt=5e-5)


def test_a_lammps_pair_dump_without_the_recipes_columns_names_the_compute(tmp_path):
    path = tmp_path / "pairs.dump"
    path.write_text("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS ff ff ff\n"
                    "0 1\n0 1\n0 1\nITEM: ENTRIES index c_pr[1] c_pr[2]\n1 1 2\n")
    atoms = dumps.frames(str(LIGGGHTS / "atoms.dump"))[0]
    atoms.step = 0
    with pytest.raises(dumps.DumpError,
                       match=r"(?s)no column .c_pl\[1\].*compute pl all pair/local"):
        dumps.state(atoms, dumps.frames(str(path))[0], LIGGGHTS_WALLS)


@pytest.fixture(scope="module")
def lammps_run(tmp_path_factory):
    """A small frictional packing falling in LAMMPS (this project's deck), undamped so that
    the pair dump's recomputed forces are the applied ones, dumped with LAMMPS' own pair
    virial (compute pressure NULL pair)."""
    tmp = tmp_path_factory.mktemp("lammps_import")
    sc = Scene.from_mapping({"particles": {"count": 60, "cell_size": 0.1},
                             "box": {"upper": [0.3, 0.3, None]},
                             "contact": {"friction": 0.3, "damping_normal": 0.0,
                                         "damping_tangential": 0.0},
                             "integrator": {"scheme": "verlet"}, "engine": {"name": "lammps"}})
    from granular.engine.initial import contact_free_state
    state = contact_free_state(sc, generate.particles(sc))
    d = deck.build(sc, state, 2e-4)
    lo, hi = deck.box(state)
    (tmp / "state.data").write_text(deck.data_file(state, d.binning, lo, hi))
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    cwd = os.getcwd()
    os.chdir(tmp)
    try:
        for c in d.setup:
            lmp.command(c)
        lmp.command("compute virial all pressure NULL pair")
        lmp.command("thermo_style custom step c_virial[*]")
        lmp.command("run 4000")
        virial = np.array([lmp.extract_compute("virial", 0, 1)[k] for k in range(6)])
        volume = lmp.get_thermo("vol")
        for kind in ("atoms", "pairs"):
            lmp.command(d.dump(kind, f"{kind}.dump"))
    finally:
        lmp.close()
        os.chdir(cwd)
    return sc, state, tmp, virial, volume


def test_a_lammps_import_has_lammps_own_pair_virial(lammps_run):
    """The pair terms of Eq. 1 (times the volume) are LAMMPS' pair virial W_ab = sum d_a F_b
    (d = x_i - x_j, F on i; pxx pyy pzz pxy pxz pyz = W / V): our moment is -W^T."""
    sc, state, tmp, virial, volume = lammps_run
    a, p = dumps.frames(str(tmp / "atoms.dump"))[0], dumps.frames(str(tmp / "pairs.dump"))[0]
    s = imports.state("lammps", a, p, dict(zip(state["wall_labels"], state["wall_position"])),
                      law(sc), dt=2e-4)
    pair = s["contact_second"] >= 0
    assert pair.sum() > 30
    only = {**s, **{k: s[k][pair] for k in ("contact_first", "contact_second", "contact_force",
                                            "contact_point")}}
    m = stress.eq1(only, 1.0)
    w = virial * volume
    for (fa, lb), k in {(0, 0): 0, (1, 1): 1, (2, 2): 2, (1, 0): 3, (2, 0): 4, (2, 1): 5}.items():
        assert m[fa, lb] == pytest.approx(-w[k], rel=1e-9, abs=1e-12 * np.abs(w).max())


def test_a_lammps_import_balances_every_particle(lammps_run):
    sc, state, tmp, _, _ = lammps_run
    a, p = dumps.frames(str(tmp / "atoms.dump"))[0], dumps.frames(str(tmp / "pairs.dump"))[0]
    s = dumps.state(a, p, dict(zip(state["wall_labels"], state["wall_position"])), law(sc))
    f = net_contact_force(s)
    f[:, 2] -= 9.81 * s["mass"]
    dumped = np.stack([a.columns[c] for c in ("fx", "fy", "fz")], axis=1)
    np.testing.assert_allclose(f, dumped, rtol=0, atol=1e-9 * np.abs(dumped).max())


RECIPE_LAW = "hertz 220000 60 damping mass_velocity tangential mindlin 88000 0.1667 0.3"
RECIPE_DECK = """units si
atom_style sphere
atom_modify map array
boundary m m m
newton off
comm_modify vel yes
region box block 0 0.3 0 0.3 0 0.6
create_box 1 box
create_atoms 1 random 30 7 NULL overlap 0.065 maxtry 200
set type 1 diameter 0.06
set type 1 density 500
velocity all create 0.0 1
pair_style granular
pair_coeff * * ${law}
fix z_min all wall/gran granular ${law} zplane 0.0 NULL contacts
fix x_min all wall/gran granular ${law} xplane 0.0 NULL contacts
fix gravity all gravity 9.81 vector 0 0 -1
fix integrate all nve/sphere
timestep 1e-4

"""


def test_the_recipes_dumps_of_a_deck_of_ones_own_import_as_a_series(tmp_path):
    """A deck written by hand with the recipe's computes and dumps (walls as
    ``f_<wall>[1..8]``, a series every 500 steps): ``granular import lammps`` with globs makes a
    compaction-like dataset whose Eq. 2 floor stress is the floor fix's own column sum and
    whose every frame balances every particle against LAMMPS' own forces."""
    recipe = dumps.PAIR_RECIPE.replace(" N ", " 500 ") + "\n" + \
        dumps.ATOM_RECIPE.replace(" N ", " 500 ").replace("f_<wall>[*] ...",
                                                          "f_z_min[*] f_x_min[*]")
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        for line in (RECIPE_DECK.replace("${law}", RECIPE_LAW) + recipe
                     + "\nrun 1500\n").splitlines():
            lmp.command(line)
    finally:
        lmp.close()
        os.chdir(cwd)
    scene = tmp_path / "scene.yaml"
    scene.write_text("box: {upper: [0.3, 0.3, null], walls: [x_min, z_min]}\n"
                     "contact: {friction: 0.3, alpha: 1.5}\n")
    out = tmp_path / "series.nc"
    assert main(["import", "lammps", "--atoms", str(tmp_path / "atoms.*.dump"), "--pairs",
                 str(tmp_path / "pairs.*.dump"), "--scene", str(scene), "--out", str(out)]) == 0
    ds = datasets.open_dataset(out, "compact")
    assert ds.sizes["time"] == 4 and np.allclose(ds["time"].values, [0, 0.05, 0.1, 0.15])
    floor = [dumps.frames(str(tmp_path / f"atoms.{k}.dump"))[0] for k in (0, 500, 1000, 1500)]
    for t, frame in enumerate(floor):
        fz = frame.columns["f_z_min[4]"].sum()
        assert ds["wall_force"].values[t, 4, 2] == pytest.approx(-fz, rel=1e-12)
    a = dumps.frames(str(tmp_path / "atoms.1500.dump"))[0]
    p = dumps.frames(str(tmp_path / "pairs.1500.dump"))[0]
    s = dumps.state(a, p, {"x_min": 0.0, "z_min": 0.0})
    f = net_contact_force(s)
    f[:, 2] -= 9.81 * s["mass"]
    dumped = np.stack([a.columns[c] for c in ("fx", "fy", "fz")], axis=1)
    np.testing.assert_allclose(f, dumped, rtol=0, atol=1e-3 * np.abs(dumped).max())
