"""The initial state without the kernels (granular.engine.initial): for particles that touch
nothing it is the engine's own full state bit for bit; where anything touches or nearly does,
it leaves the decision to the engine, a touching pair among many included."""

import numpy as np
import pytest

from granular.engine.engine import Engine
from granular.engine.initial import MARGIN, contact_free_state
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


@pytest.mark.parametrize("gap", [0.0, 0.5 * MARGIN])
def test_a_grid_of_touching_cells_is_left_to_the_engine(gap):
    """Generated spheres of the cell's diameter touch their neighbours a cell away."""
    r = 0.05
    scene = Scene.from_mapping({"name": "grid", "particles": {
        "radius_min": r, "radius_max": r, "cell_size": 2 * r * (1 + gap)}})
    assert contact_free_state(scene, generate.particles(scene)) is None


def test_a_grid_just_apart_gives_the_engines_full_state():
    r = 0.05
    scene = Scene.from_mapping({"name": "grid", "particles": {
        "radius_min": r, "radius_max": r, "cell_size": 2 * r * (1 + 4 * MARGIN)}})
    particles = generate.particles(scene)
    state = contact_free_state(scene, particles)
    assert state is not None
    assert_same_dataset(datasets.state_dataset(state),
                        datasets.state_dataset(Engine(scene, particles).full_state()))


@pytest.mark.parametrize("seed", range(5))
def test_one_near_pair_among_many_explicit_spheres_is_found(seed):
    """Spheres scattered well apart, and one pair anywhere among them within MARGIN of
    touching: the search finds it; without that pair the state is the engine's."""
    rng = np.random.default_rng(seed)
    r = 0.02
    centres = (np.stack(np.meshgrid(*[np.arange(6)] * 3, indexing="ij"), -1).reshape(-1, 3)
               * 0.1 + 0.1 + rng.uniform(-0.02, 0.02, (216, 3)))
    k = int(rng.integers(len(centres)))
    direction = rng.standard_normal(3)
    near = centres[k] + 2 * r * (1 + 0.5 * MARGIN) * direction / np.linalg.norm(direction)
    for position, expect_none in ((np.vstack([centres, near]), True), (centres, False)):
        scene = Scene.from_mapping({
            "name": "scattered", "particles": {"explicit": {
                "position": position.tolist(), "radius": r, "overlap_tolerance": 0.5}},
            "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.8, 0.8, None], "walls": ["z_min"]}})
        particles = generate.explicit_particles(scene)
        state = contact_free_state(scene, particles)
        assert (state is None) == expect_none
        if state is not None:
            assert_same_dataset(datasets.state_dataset(state),
                                datasets.state_dataset(Engine(scene, particles).full_state()))
