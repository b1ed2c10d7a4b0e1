"""The scene's law in LAMMPS (granular.lammps.deck) read back by the one reader
(granular.lammps.dumps): one contact of each kind gives this project's force to rounding, or
by the departures docs/lammps.md states, which are checked as formulas here: Hooke's binned
stiffness within its stated error, and LAMMPS' tangential velocity taken with the radii
rather than the levers to the contact point."""

import os

import numpy as np
import pytest

from granular.engine.engine import Engine
from granular.lammps import deck, dumps
from granular.lammps.runs import law
from granular.model import generate
from granular.model.materials import pair_coefficients
from granular.model.scene import Scene

# isort: off
from mpi4py import MPI  # noqa: F401  (before lammps: its wheel finds libmpi through it)
import lammps
# isort: on

THREE = {"position": [[0.05, 0.05, 0.029], [0.05, 0.05, 0.0905], [0.0295, 0.11, 0.1]],
         "radius": [0.03, 0.0325, 0.0299], "overlap_tolerance": 0.1,
         "velocity": [[0.01, -0.02, 0.003], [-0.004, 0.01, -0.02], [0.0, 0.0, 0.0]]}
"""A sphere on the floor, one on top of it, one against the x_min wall: a pair, a floor contact
and a side-wall contact, each moving."""


def scene(alpha=1.0, mu=0.0, omega=False, **engine):
    ex = dict(THREE)
    if omega:
        ex["angular_velocity"] = [[1.0, 2.0, 3.0], [-2.0, 0.5, 1.0], [0.0, 0.0, 4.0]]
    return Scene.from_mapping({
        "particles": {"explicit": ex},
        "box": {"lower": [0, 0, 0], "upper": [0.3, 0.3, None], "walls": ["x_min", "z_min"]},
        "contact": {"friction": mu, "alpha": alpha}, "integrator": {"scheme": "verlet"},
        "gravity": [0, 0, 0], "engine": {"name": "lammps", **engine}})


def lammps_state(sc, state, dt, tmp):
    """The state LAMMPS reads back after ``run 0`` of the deck of ``sc`` from ``state``."""
    d = deck.build(sc, state, dt)
    lo, hi = deck.box(state)
    with open(os.path.join(tmp, "state.data"), "w") as fh:
        fh.write(deck.data_file(state, d.binning, lo, hi))
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        lmp.command(f"shell cd {tmp}")
        for c in d.setup:
            lmp.command(c)
        lmp.command("run 0")
        for kind in ("atoms", "pairs"):
            lmp.command(d.dump(kind, f"{tmp}/{kind[0]}.dump"))
    finally:
        lmp.close()
    a, p = dumps.frames(f"{tmp}/a.dump")[0], dumps.frames(f"{tmp}/p.dump")[0]
    return dumps.state(a, p, dict(zip(state["wall_labels"], state["wall_position"])), law(sc)), d


def both(sc, tmp):
    eng = Engine(sc, generate.particles(sc))
    ours = eng.full_state()
    theirs, d = lammps_state(sc, ours, eng.dt, tmp)
    key = lambda s: {(int(a), int(b)): k for k, (a, b) in        # noqa: E731
                     enumerate(zip(s["contact_first"], s["contact_second"]))}
    ko, kt = key(ours), key(theirs)
    assert set(ko) == set(kt) == {(0, 1), (0, -5), (2, -1)}   # pair, floor, x_min
    return ours, theirs, ko, kt, d


@pytest.mark.parametrize("alpha", [1.0, 1.5])
@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_each_contact_gives_the_engines_force_to_rounding(tmp_path, alpha, mu):
    """Without spin, a Hooke or Hertz pair, floor and wall contact, moving (dashpots) and
    frictional (tangential dashpot, the history starting at zero in both), gives this
    project's force and contact point to rounding once the bins isolate every radius."""
    sc = scene(alpha, mu, stiffness_tolerance=1e-6, wall_stiffness_tolerance=1e-6)
    ours, theirs, ko, kt, d = both(sc, str(tmp_path))
    assert d.binning.pair_error < 1e-6 and d.binning.wall_error < 1e-6
    for c in ko:
        fo, ft = ours["contact_force"][ko[c]], theirs["contact_force"][kt[c]]
        assert np.abs(fo - ft).max() <= 1e-14 * np.abs(fo).max(), c
        np.testing.assert_allclose(theirs["contact_point"][kt[c]], ours["contact_point"][ko[c]],
                                   rtol=0, atol=1e-15)
    np.testing.assert_allclose(theirs["wall_force"], ours["wall_force"], rtol=1e-14, atol=1e-16)


def test_hookes_binned_stiffness_errs_by_no_more_than_the_binning_states(tmp_path):
    """Coarse bins: every normal force differs from the engine's by at most the stated
    largest error of its kind (pair or wall), and by more than rounding."""
    sc = scene(1.0, 0.0, stiffness_tolerance=0.05, wall_stiffness_tolerance=0.05)
    ours, theirs, ko, kt, d = both(sc, str(tmp_path))
    for c in ko:
        fo, ft = ours["contact_force"][ko[c]], theirs["contact_force"][kt[c]]
        err = np.linalg.norm(fo - ft) / np.linalg.norm(fo)
        bound = d.binning.pair_error if c[1] >= 0 else d.binning.wall_error
        assert err <= bound * (1 + 1e-12), (c, err, bound)
    worst = max(np.linalg.norm(ours["contact_force"][ko[c]] - theirs["contact_force"][kt[c]])
                for c in ko)
    assert worst > 1e-9


@pytest.mark.parametrize("alpha", [1.0, 1.5])
def test_spin_shows_lammps_tangential_velocity_from_the_radii(tmp_path, alpha):
    """With spin, the frictional force differs by the tangential dashpot on the difference
    of the two relative velocities: LAMMPS takes the spin at the radii (R_i w_i + R_j w_j) x n,
    this project at the levers to the contact point, R - h/2 for a pair and R - h for a wall,
    so the difference is -gamma_t m_ij (h/2 (w_i + w_j) x n), or -gamma_t m_i h w_i x n."""
    sc = scene(alpha, 0.3, omega=True, stiffness_tolerance=1e-6, wall_stiffness_tolerance=1e-6)
    ours, theirs, ko, kt, _ = both(sc, str(tmp_path))
    pc = pair_coefficients(sc)
    pos, r, m, w = (ours[k] for k in ("position", "radius", "mass", "angular_velocity"))
    for (i, j), k in ko.items():
        if j >= 0:
            d = pos[i] - pos[j]
            n = d / np.linalg.norm(d)
            h = r[i] + r[j] - np.linalg.norm(d)
            dv = 0.5 * h * np.cross(w[i] + w[j], n)
            m_ij = m[i] * m[j] / (m[i] + m[j])
        else:
            axis = {-1: 0, -5: 2}[j]
            n = np.eye(3)[axis]
            h = r[i] - pos[i, axis]
            dv = h * np.cross(w[i], n)
            m_ij = m[i]
        expected = -pc.gamma_t * m_ij * dv
        diff = ours["contact_force"][k] - theirs["contact_force"][kt[(i, j)]]
        assert np.linalg.norm(diff) > 0
        np.testing.assert_allclose(diff, expected, rtol=1e-9,
                                   atol=1e-12 * np.linalg.norm(ours["contact_force"][k]))
