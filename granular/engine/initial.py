"""The initial state of particles that touch nothing, without the kernels: what ``initial.nc``
holds for the paper's grid, whose spheres start apart.

An engine's first force evaluation of such particles finds no contact, so its full state
(:meth:`granular.engine.engine.Engine.full_state`) is the particles as given, no contacts,
zero wall forces and the walls where the scene puts them. :func:`contact_free_state` builds
that state directly, bit for bit, when every pair and every particle-wall gap is clearly
open; where one is within a relative :data:`MARGIN` of touching (or a value is not finite),
it returns None and the engine decides, as its kernels round. This module imports neither
numba nor, for generated spheres, scipy's tree, so a job that only generates starts in a
fraction of a second.

Units: SI (m, m/s, kg, N). Walls: a wall's plane is ``n . x = offset`` with its inward normal
``n`` (:mod:`granular.engine.contact`); a particle touches it when its centre is closer than
its radius.
"""

import numpy as np

from ..model.scene import WALL_LABELS
from ..model.timestep import choose_dt
from .walls import WallSet

MARGIN = 1e-9
"""A gap counts as open here when it exceeds the contact distance by this fraction of it: far
above the kernels' rounding, so both agree that there is no contact."""


def contact_free_state(scene, particles):
    """The full state dict of ``particles`` (a dict as :func:`granular.model.generate.particles`
    makes) at stage time 0, when no two spheres and no sphere and wall are within
    :data:`MARGIN` of touching; None otherwise. The time step is chosen as the engine would,
    so a refused ``integrator.dt`` is refused here too
    (:class:`granular.model.timestep.TimeStepError`)."""
    pos, radius = particles["position"], particles["radius"]
    if not (np.isfinite(pos).all() and np.isfinite(radius).all()):
        return None
    walls = WallSet.of_scene(scene)
    gap = pos @ walls.normal.T - walls.offset             # (n, walls) centre-to-plane (m)
    if (gap <= radius[:, None] * (1.0 + MARGIN)).any():
        return None
    if len(radius) > 1 and not _pairs_apart(scene, pos, radius):
        return None
    choose_dt(scene, pos, particles["velocity"], radius, particles["mass"])
    nw = len(walls.labels)
    state = {k: np.array(particles[k], dtype=float) for k in
             ("position", "velocity", "angular_velocity", "radius", "mass")}
    state.update(time=0.0, step=0, wall_labels=list(walls.labels),
                 wall_position=walls.sign * walls.offset, wall_velocity=np.zeros((nw, 3)),
                 contact_first=np.zeros(0, dtype=np.int64),
                 contact_second=np.zeros(0, dtype=np.int64), contact_force=np.zeros((0, 3)),
                 contact_point=np.zeros((0, 3)), tangential_displacement=np.zeros((0, 3)),
                 wall_force=np.zeros((len(WALL_LABELS), 3)))
    return state


def _pairs_apart(scene, pos, radius):
    """Whether every two spheres are more than :data:`MARGIN` apart. Generated spheres sit at
    the centres of cells ``particles.cell_size`` wide
    (:func:`granular.model.generate.grid_centres`), so the closest two are a cell apart;
    explicit ones are searched with scipy's tree, as the scene's own overlap check does."""
    reach = 2.0 * float(radius.max()) * (1.0 + 2.0 * MARGIN)
    if scene.particles.explicit is None:
        return scene.particles.cell_size > reach
    from scipy.spatial import cKDTree  # imported already by the explicit scene's check
    i, j = cKDTree(pos).query_pairs(reach, output_type="ndarray").T.reshape(2, -1)
    d2 = ((pos[i] - pos[j]) ** 2).sum(axis=1)
    return not (d2 <= ((radius[i] + radius[j]) * (1.0 + MARGIN)) ** 2).any()
