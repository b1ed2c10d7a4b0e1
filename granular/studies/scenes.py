"""Hand-placed scenes the studies share."""

import numpy as np

from ..model.scene import Scene


def explicit_scene(position, radius, velocity, name="scene", **sections):
    """A validated scene of explicit spheres at ``position`` (N, 3) m with ``radius`` (m, one
    or N) and ``velocity`` (N, 3) m/s: no walls, no gravity and no checkpoints unless a
    section given says otherwise; other sections take the schema defaults."""
    mapping = {"box": {"walls": []}, "gravity": [0.0, 0.0, 0.0],
               "checkpoint": {"interval": None}, "name": name}
    mapping.update(sections)
    mapping["particles"] = {"explicit": {"position": np.asarray(position, float).tolist(),
                                         "velocity": np.asarray(velocity, float).tolist(),
                                         "radius": radius, "overlap_tolerance": 1e-3}}
    return Scene.from_mapping(mapping)
