"""The walls of a run as a scene or a saved state names them (:class:`WallSet`): their labels,
positions along their axes and velocities, from which the engine makes its
:class:`granular.engine.state.Walls` group (:mod:`granular.engine.engine`).

Units: m, m/s. The labels, normals and signs are the scene's (:mod:`granular.model.scene`);
see :mod:`granular.engine.contact` for the planes' sign conventions.
"""

from dataclasses import dataclass

import numpy as np

from ..model.scene import WALL_LABELS, wall_normal, wall_sign


@dataclass
class WallSet:
    """The walls of a run as a scene or a state names them: labels, each wall's coordinate
    along its axis (m) and velocity (m/s); the inward normals, plane offsets
    (``n . x = offset``) and their rates follow."""
    labels: list
    position: np.ndarray
    velocity: np.ndarray = None

    def __post_init__(self):
        self.position = np.asarray(self.position, dtype=float).copy()
        n = len(self.labels)
        self.velocity = (np.zeros((n, 3)) if self.velocity is None
                         else np.asarray(self.velocity, dtype=float).reshape(n, 3).copy())
        self.normal = np.array([wall_normal(lb) for lb in self.labels]).reshape(n, 3)
        self.index = np.array([WALL_LABELS.index(lb) for lb in self.labels], dtype=np.int64)
        self.sign = np.array([wall_sign(lb) for lb in self.labels], dtype=float)

    @property
    def offset(self):
        return self.sign * self.position

    @property
    def speed(self):
        """Rate of change of each offset (m/s): ``n . v``."""
        return (np.einsum("wi,wi->w", self.normal, self.velocity) if len(self.labels)
                else np.zeros(0))

    @classmethod
    def of_scene(cls, scene):
        labels = list(scene.box.walls)
        return cls(labels, [scene.box.bound(lb) for lb in labels])

    @classmethod
    def of_state(cls, s):
        """The walls saved with a state dict, at rest."""
        return cls(list(s["wall_labels"]), s["wall_position"],
                   np.zeros((len(s["wall_labels"]), 3)))


def touching(label, position, radius):
    """The coordinate (m) along its axis at which wall ``label`` touches the outermost of the
    spheres at ``position`` (n, 3) with ``radius`` (n,), and no sphere overlaps it by even a
    rounding error (at h > 0 the dashpot would already push with gamma m v_n)."""
    ax = "xyz".index(label[0])
    top = label.endswith("max")
    x = position[:, ax]
    touch = (x + radius).max() if top else (x - radius).min()
    away = np.inf if top else -np.inf
    while (radius - ((touch - x) if top else (x - touch))).max() > 0.0:
        touch = np.nextafter(touch, away)
    return touch
