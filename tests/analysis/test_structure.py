"""granular.analysis.structure: Steinhardt's Q6 of perfect lattices against the values of
Steinhardt, Nelson & Ronchetti (1983, Table I) and of a random gas against E[Q6^2] = 1/N_b,
the crystal-like fraction of a lattice and a gas, the coordination of a simple cubic packing
in a box (counted by hand) and the layers of its wall profile."""

import itertools

import numpy as np
import pytest
from scipy.special import sph_harm_y

from granular.analysis import structure as st

FCC = 0.57452
HCP = 0.48476
BCC_14 = 0.51069
SC = 0.35355
BCC_8 = 0.62854
"""Q6 of the lattices with their first shells (Steinhardt et al. 1983, Table I: fcc, hcp, bcc
with its 8 + 6 neighbours, simple cubic with 6); the 8 corners of a cube alone (bcc's first
shell only) give 0.6285 (Mickel et al. 2013, J. Chem. Phys. 138, 044501, Table I)."""


def _lattice(basis, n):
    cells = np.array(list(itertools.product(range(n), repeat=3)), float)
    return (cells[:, None, :] + np.asarray(basis, float)[None]).reshape(-1, 3)


def _hcp(n):
    """hcp of nearest-neighbour distance 1: triangular layers, ABAB along z."""
    out = []
    for k in range(n):
        shift = np.array([0.5, np.sqrt(3) / 6]) if k % 2 else np.zeros(2)
        for i, j in itertools.product(range(n), repeat=2):
            xy = np.array([i + 0.5 * (j % 2), j * np.sqrt(3) / 2]) + shift
            out.append([*xy, k * np.sqrt(2.0 / 3.0)])
    return np.array(out)


def _full(position, cutoff, shell):
    """q6 of the particles, Q6 over the particles with the whole first shell, and the mask."""
    pairs = st.neighbours(position, np.full(len(position), 0.1), "cutoff", cutoff)
    q6m, q, count, _ = st.q6(position, pairs)
    full = count == shell
    _, _, _, big = st.q6(position, pairs, select=full)
    return q6m, q, full, big, pairs


@pytest.mark.parametrize("name,position,cutoff,shell,expected", [
    ("fcc", _lattice([[0, 0, 0], [.5, .5, 0], [.5, 0, .5], [0, .5, .5]], 5) * np.sqrt(2),
     1.2, 12, FCC),
    ("hcp", _hcp(7), 1.2, 12, HCP),
    ("bcc, 14 neighbours", _lattice([[0, 0, 0], [.5, .5, .5]], 5), 1.1, 14, BCC_14),
    ("bcc, 8 neighbours", _lattice([[0, 0, 0], [.5, .5, .5]], 5), 0.9, 8, BCC_8),
    ("simple cubic", _lattice([[0, 0, 0]], 5), 1.1, 6, SC),
])
def test_q6_of_perfect_lattices(name, position, cutoff, shell, expected):
    """Every fully coordinated particle has the lattice's q6, and so has Q6 over them."""
    _, q, full, big, _ = _full(position, cutoff, shell)
    assert full.sum() >= 8, name
    assert q[full] == pytest.approx(expected, abs=5e-5), name
    assert big == pytest.approx(expected, abs=5e-5), name


def test_q6_does_not_depend_on_the_lattice_orientation():
    rng = np.random.default_rng(3)
    rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    fcc = _lattice([[0, 0, 0], [.5, .5, 0], [.5, 0, .5], [0, .5, .5]], 4) * np.sqrt(2)
    _, q, full, _, _ = _full(fcc @ rotation.T, 1.2, 12)
    assert q[full] == pytest.approx(FCC, abs=5e-5)


def test_harmonics_match_scipy():
    rng = np.random.default_rng(4)
    u = rng.normal(size=(20, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    theta, phi = np.arccos(u[:, 2]), np.arctan2(u[:, 1], u[:, 0])
    expected = np.stack([sph_harm_y(6, m, theta, phi) for m in range(-6, 7)], axis=1)
    np.testing.assert_allclose(st.spherical_harmonics(u), expected, atol=1e-12)


@pytest.fixture(scope="module")
def gas():
    """2 000 uniform random points in a unit cube, neighbours within 0.18 (about 24 each)."""
    rng = np.random.default_rng(5)
    position = rng.uniform(size=(2000, 3))
    pairs = st.neighbours(position, np.full(2000, 0.01), "cutoff", 0.18)
    inner = np.all((position > 0.2) & (position < 0.8), axis=1)
    return position, pairs, inner


def test_q6_of_a_random_gas(gas):
    """Bonds of random directions: E[Q6^2] = 1/N_b over N_b bonds and E[N_b(i) q6(i)^2] = 1
    per particle (the addition theorem). Over the interior particles (isotropic neighbours),
    Q6 lies within 3/sqrt(N_b) and far below a crystal's, and the per-particle mean of
    N_b q6^2 within 10 % of 1."""
    position, pairs, inner = gas
    q6m, q, count, _ = st.q6(position, pairs)
    _, _, _, big = st.q6(position, pairs, select=inner)
    bonds = count[inner].sum()
    assert big < 3.0 / np.sqrt(bonds) < 0.1
    assert np.mean(count[inner] * q[inner] ** 2) == pytest.approx(1.0, rel=0.1)


def test_crystal_fraction_of_a_lattice_and_a_gas(gas):
    fcc = _lattice([[0, 0, 0], [.5, .5, 0], [.5, 0, .5], [0, .5, .5]], 5) * np.sqrt(2)
    q6m, _, full, _, pairs = _full(fcc, 1.2, 12)
    crystal = st.crystal_like(q6m, pairs)
    assert crystal[full].all()
    position, pairs, inner = gas
    q6m, _, _, _ = st.q6(position, pairs)
    assert st.crystal_like(q6m, pairs)[inner].mean() < 0.02


def _cubic_box(n=4, r=0.5, squeeze=0.01):
    """n^3 spheres of radius r on a simple cubic lattice of spacing 2r - squeeze (each overlaps
    its lattice neighbours), in a box whose walls are r - squeeze/2 from the outer centres."""
    a = 2 * r - squeeze
    position = _lattice([[0, 0, 0]], n) * a + (r - squeeze / 2)
    side = (n - 1) * a + 2 * (r - squeeze / 2)
    walls = {"x_min": 0.0, "x_max": side, "y_min": 0.0, "y_max": side, "z_min": 0.0,
             "z_max": side}
    return position, np.full(len(position), r), walls, side, a


def test_coordination_of_a_simple_cubic_packing():
    """n^3 spheres: 3 n^2 (n - 1) pair contacts, 6 n^2 wall contacts, so Z = 6 (n - 1)/n and,
    walls counted, 6; one sphere touching nothing is a rattler and leaves Z_m at 6."""
    n = 4
    position, radius, walls, side, _ = _cubic_box(n)
    c = st.coordination(position, radius, walls)
    assert c["pair_contacts"].sum() == 2 * 3 * n * n * (n - 1)
    assert c["wall_contacts"].sum() == 6 * n * n
    assert c["z_pairs"] == pytest.approx(6 * (n - 1) / n)
    assert c["z_walls"] == pytest.approx(6.0)
    lone = np.vstack([position, [[side + 5, side / 2, side / 2]]])   # beyond x_max
    c = st.coordination(lone, np.append(radius, 0.5), walls)
    assert c["rattler_fraction"] == pytest.approx(1 / (n ** 3 + 1))
    assert c["z_mechanical"] == pytest.approx(6.0)


def test_contacts_are_overlaps():
    position = np.array([[0, 0, 0], [0.99, 0, 0], [2.01, 0, 0]], float)
    pairs = st.neighbours(position, np.full(3, 0.5), "contacts")
    assert pairs.tolist() == [[0, 1]]


def test_wall_profile_of_a_simple_cubic_packing():
    """Layers at h = r, r + a, r + 2a from each lateral wall, nothing between them; the
    contact layer covers pi/4 of the wall (a square layer of touching discs), and each layer's
    peak is the layer's n^2 centres over (wall area x bin x mean density)."""
    n = 6
    position, radius, walls, side, a = _cubic_box(n, squeeze=1e-6)
    lower, upper = np.zeros(3), np.full(3, side)
    h, profiles, scalars, coverage = st.wall_profiles(position, radius, walls, lower, upper,
                                                      bin_width=0.05, depth=3.0)
    layer = n * n / (side * side * 0.05 * n ** 3 / side ** 3)
    for label in st.LATERAL:
        p = profiles[label]
        peaks = np.flatnonzero(p)
        centres = h[peaks]
        np.testing.assert_allclose(centres, 0.5 + a * np.arange(3), atol=0.025)
        assert p[peaks] == pytest.approx(layer)
        assert scalars[label]["second_peak"] == pytest.approx(layer)
        assert scalars[label]["layering"] == pytest.approx(layer)
        assert coverage[label] == pytest.approx(np.pi / 4, rel=1e-4)


def test_measure_of_a_lattice_packing():
    """The whole measurement on the simple cubic box: q6 of the interior is the lattice's
    (neighbours within 1.3 diameters: only the first shell), its crystal fraction 1 when a
    particle needs 6 crystal-like bonds (its whole shell: the default 7 is for 12 neighbours),
    Z 6."""
    position, radius, walls, side, _ = _cubic_box(7)
    m = st.measure(position, radius, walls, np.zeros(3), np.full(3, side), min_bonds=6)
    assert m["q6_interior"] == pytest.approx(SC, abs=1e-4)
    assert m["crystal_fraction_interior"] == 1.0
    assert m["z_walls"] == pytest.approx(6.0)
    assert m["profile"].shape == (4, len(m["wall_distance"]))
