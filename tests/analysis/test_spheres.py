"""Representative spheres: exact porosity of known arrangements, stress of a uniform packing."""

import math

import numpy as np
import pytest

from granular.analysis import spheres, stress
from granular.model.scene import WALL_LABELS

from test_stress import cubic_lattice_state


def _cap(r, t):
    return math.pi * t * t * (3 * r - t) / 3


def _state(pos, r, first=(), second=(), point=(), walls=(), wall_position=()):
    n = len(pos)
    return dict(position=np.asarray(pos, float), radius=np.full(n, r),
                contact_first=np.asarray(first, np.int64),
                contact_second=np.asarray(second, np.int64),
                contact_force=np.zeros((len(first), 3)),
                contact_point=np.asarray(point, float).reshape(-1, 3),
                wall_labels=list(walls), wall_position=np.asarray(wall_position, float))


def test_porosity_of_two_overlapping_particles_inside_a_sphere():
    """Two particles overlapping by a lens, both inside the sphere: solid = 2 V_p - lens."""
    r, d = 0.03, 0.05
    st = _state([[0, 0, 0], [d, 0, 0]], r, [0], [1], [[d / 2, 0, 0]])
    m = spheres.measure(st, [[0.02, 0, 0]], 0.2, [-1, -1, -1], [1, 1, 1])
    lens = math.pi * (2 * r - d) ** 2 * (d * d + 4 * d * r) / (12 * d)
    solid = 2 * 4 / 3 * math.pi * r ** 3 - lens
    assert m["solid_volume"][0] == pytest.approx(solid, rel=1e-12)
    assert m["porosity"][0] == pytest.approx(1 - solid / (4 / 3 * math.pi * 0.2 ** 3), rel=1e-12)
    assert m["n_particles"][0] == 2


def test_porosity_next_to_a_wall_excludes_the_cap_and_clips_the_sphere():
    """A particle pushed 1 cm into the floor inside a sphere that the floor cuts: the sphere's
    volume loses its cap below the floor, the material loses the particle's cap."""
    r, big = 0.03, 0.2
    st = _state([[0, 0, 0.02]], r, [0], [-1 - WALL_LABELS.index("z_min")], [[0, 0, 0.0]],
                ["z_min"], [0.0])
    m = spheres.measure(st, [[0, 0, 0.05]], big, [-1, -1, 0.0], [1, 1, 1])
    v_sphere = 4 / 3 * math.pi * big ** 3 - _cap(big, big - 0.05)
    solid = 4 / 3 * math.pi * r ** 3 - _cap(r, 0.01)
    assert m["volume"][0] == pytest.approx(v_sphere, rel=1e-12)
    assert m["solid_volume"][0] == pytest.approx(solid, rel=1e-12)


def test_particle_cut_by_the_measurement_sphere_counts_its_lens():
    """A particle straddling the sphere's surface contributes exactly their lens."""
    r, big, d = 0.03, 0.1, 0.11
    st = _state([[d, 0, 0]], r)
    m = spheres.measure(st, [[0, 0, 0]], big, [-1, -1, -1], [1, 1, 1])
    lens = (math.pi * (r + big - d) ** 2 * (d * d + 2 * d * (r + big) - 3 * (big - r) ** 2)
            / (12 * d))
    assert m["solid_volume"][0] == pytest.approx(lens, rel=1e-12)
    assert m["n_particles"][0] == 0          # its centre is outside


def test_uniform_packing_sphere_stress_equals_whole_volume_stress():
    """On a uniform cubic lattice under pressure p, a large measurement sphere gives the
    whole-volume stress of Eq. 1 up to its own solid-fraction sampling (exactly
    -p (1 - n_S)/(pi/6)), and that is within 2 % of -p."""
    p, r, n = 500.0, 0.01, 12
    st, _ = cubic_lattice_state(n, r, p)
    centre = np.full((1, 3), n * r)          # box centre, a lattice point between particles
    m = spheres.measure(st, centre, 8 * r)
    solid_fraction = 1 - m["porosity"][0]
    whole = stress.eq1(st)
    np.testing.assert_allclose(m["stress"][0], whole * solid_fraction / (math.pi / 6),
                               atol=1e-9 * p)
    np.testing.assert_allclose(m["stress"][0], whole, atol=0.02 * p)


def test_lattice_covers_the_box_from_wall_to_wall():
    """Lattice centres form an even grid that includes both walls of each axis, so the field
    is interpolated, not extrapolated, up to the walls."""
    axes = spheres.lattice_axes([0, 0, 0], [0.7, 0.6, 1.1], 0.1)
    assert [len(a) for a in axes] == [8, 7, 12]
    np.testing.assert_allclose(axes[0], np.arange(8) * 0.1, atol=1e-15)
    np.testing.assert_allclose(axes[2][[0, -1]], [0.0, 1.1])


def test_sphere_on_a_corner_is_clipped_to_an_eighth():
    """A representative sphere centred on a box corner keeps exactly an eighth of its volume,
    and an empty one has zero stress and porosity one."""
    st = _state([[0.5, 0.5, 0.5]], 0.03)
    m = spheres.measure(st, [[0.0, 0.0, 0.0]], 0.1, [0, 0, 0], [1, 1, 1])
    assert m["volume"][0] == pytest.approx(4 / 3 * math.pi * 0.1 ** 3 / 8, rel=1e-12)
    assert m["porosity"][0] == 1.0 and not m["stress"].any()
