"""The initial state without the kernels (granular.engine.initial): for particles that touch
nothing it is the engine's own full state bit for bit; where anything touches or nearly does,
it leaves the decision to the engine; its pair search misses no close pair."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from granular.engine.engine import Engine
from granular.engine.initial import MARGIN, close_pairs, contact_free_state
from granular.io import datasets
from granular.model import generate
from granular.model.scene import Scene
from granular.model.timestep import TimeStepError


def assert_same_dataset(a, b):
    assert set(a.variables) == set(b.variables)
    for name in a.variables:
        x, y = a[name].values, b[name].values
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name


@pytest.mark.parametrize("overrides", [
    {},                                                         # the paper's scene, N = 1980
    {"contact": {"friction": 0.3}, "particles": {"seed": 7}},
    {"particles": {"count": 24}, "box": {"upper": [0.3, 0.2, None]},
     "wall_material": {"youngs_modulus": 2.0e11, "poisson_ratio": 0.3}},
])
def test_a_grid_that_touches_nothing_gives_the_engines_full_state(overrides):
    scene = Scene.from_mapping({"name": "grid", **overrides})
    particles = generate.particles(scene)
    state = contact_free_state(scene, particles)
    assert state is not None
    engine = Engine(scene, particles).full_state()
    assert len(engine["contact_first"]) == 0
    assert_same_dataset(datasets.state_dataset(state), datasets.state_dataset(engine))


def explicit(position, radius, walls=("z_min",)):
    return Scene.from_mapping({
        "name": "pair",
        "particles": {"explicit": {"position": position, "radius": radius,
                                   "overlap_tolerance": 0.5}},
        "box": {"lower": [0.0, 0.0, 0.0], "upper": [1.0, 1.0, None], "walls": list(walls)}})


@pytest.mark.parametrize("gap", [-1e-3, 0.0, 0.5 * MARGIN])
def test_a_pair_in_touch_or_nearly_is_left_to_the_engine(gap):
    r = 0.05
    scene = explicit([[0.5, 0.5, 0.5], [0.5, 0.5, 0.5 + 2 * r * (1 + gap)]], r)
    assert contact_free_state(scene, generate.explicit_particles(scene)) is None


@pytest.mark.parametrize("gap", [-1e-3, 0.0, 0.5 * MARGIN])
def test_a_sphere_on_a_wall_is_left_to_the_engine(gap):
    r = 0.05
    scene = explicit([[0.5, 0.5, r * (1 + gap)]], r)
    assert contact_free_state(scene, generate.explicit_particles(scene)) is None


def test_a_clear_gap_is_open_and_the_engine_agrees():
    r = 0.05
    scene = explicit([[0.5, 0.5, 0.5], [0.5, 0.5, 0.5 + 2 * r * (1 + 4 * MARGIN)]], r)
    particles = generate.explicit_particles(scene)
    state = contact_free_state(scene, particles)
    assert state is not None
    assert_same_dataset(datasets.state_dataset(state),
                        datasets.state_dataset(Engine(scene, particles).full_state()))


def test_a_refused_time_step_is_refused_here_too():
    scene = Scene.from_mapping({"name": "grid", "integrator": {"dt": 1.0e-2}})
    with pytest.raises(TimeStepError, match="integrator.dt"):
        contact_free_state(scene, generate.particles(scene))


@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 120), reach=st.floats(0.02, 0.6), seed=st.integers(0, 2 ** 16))
def test_close_pairs_finds_every_pair_within_reach(n, reach, seed):
    pos = np.random.default_rng(seed).uniform(-1.0, 1.0, (n, 3))
    i, j = close_pairs(pos, reach)
    assert (i < j).all() and len(set(zip(i, j))) == len(i)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    want = {(a, b) for a, b in zip(*np.nonzero(np.triu(d < reach, 1)))}
    assert want <= set(zip(i.tolist(), j.tolist()))
