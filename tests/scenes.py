"""Small scenes shared by the tests."""

import copy

import numpy as np

from granular.model import generate
from granular.model.scene import Scene

_TINY = {
    "particles": {"count": 12, "radius_min": 0.030, "radius_max": 0.035, "total_mass": None},
    "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.2, 0.2, None],
            "walls": ["x_min", "x_max", "y_min", "y_max", "z_min"]},
    "settle": {"kinetic_energy_threshold": 1.0e-5, "window": 0.2, "max_time": 5.0,
               "snapshot_times": [0.2]},
    "compact": {"duration": 0.05, "sample_interval": 0.01},
}


def tiny(name="tiny", friction=0.3, snapshot_times=(0.2,)):
    """12 particles in 3 layers of 2 x 2 cells (0.2 x 0.2 m box): generate, settle (about 2 s
    of simulated time) and compact run in about a second."""
    m = copy.deepcopy(_TINY)
    m["name"] = name
    m["contact"] = {"friction": friction}
    m["settle"]["snapshot_times"] = list(snapshot_times)
    return m


def packing(friction=0.3, scheme="gear5", n_side=6, seed=3):
    """A small dense packing in a closed box: ``n_side**3`` spheres on a jittered lattice
    closer than their diameter (overlaps of up to about 8 % of a radius), random velocities
    and spins, gravity on. Returns ``(scene, particles)``."""
    rng = np.random.default_rng(seed)
    r = 0.03
    spacing = 1.9 * r
    g = (np.arange(n_side) + 0.5) * spacing
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pos += rng.uniform(-0.02, 0.02, pos.shape) * r
    radius = rng.uniform(0.97, 1.0, len(pos)) * r
    vel = rng.normal(0.0, 0.05, pos.shape)
    spin = rng.normal(0.0, 2.0, pos.shape)
    side = n_side * spacing
    scene = Scene.from_mapping({
        "particles": {"explicit": {"position": pos.tolist(), "radius": radius.tolist(),
                                   "velocity": vel.tolist(), "angular_velocity": spin.tolist(),
                                   "overlap_tolerance": 0.5}},
        "box": {"lower": [0.0, 0.0, 0.0], "upper": [side, side, side],
                "walls": ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"]},
        "contact": {"friction": friction},
        "integrator": {"scheme": scheme, "dt": 1e-4}})
    return scene, generate.particles(scene)
