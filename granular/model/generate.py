"""Initial particles: the paper's grid generation (section 3.2) or a scene's explicit list.

Units: SI (m, m/s, kg). A generated scene puts one particle at the centre of each cubic cell
of ``particles.cell_size`` above the floor, filling the box's x-y footprint layer by layer
from the bottom (x fastest, then y, then z) until ``count`` are placed. Radii are uniform in
[radius_min, radius_max]; speeds uniform in [0, max_speed] with isotropic directions; all from
one seeded generator, drawn in that order, so a seed fixes the scene bit for bit. With
``total_mass`` the density is scaled so the particles weigh exactly that (the paper fixes
M = 143.7 kg); it applies to generated scenes only, an explicit list keeps ``density``.
"""

import numpy as np

from .memory import check_memory


def sphere_volume(radius):
    """Volume (m^3) of spheres of the given radii (m)."""
    return 4.0 / 3.0 * np.pi * np.asarray(radius) ** 3


def grid_centres(scene):
    """The first ``count`` cell centres (count, 3), layer by layer from the floor (m)."""
    p = scene.particles
    lower, upper = scene.box.lower, scene.box.upper
    c = p.cell_size
    nx = int(np.floor((upper[0] - lower[0]) / c + 1e-9))
    ny = int(np.floor((upper[1] - lower[1]) / c + 1e-9))
    k = np.arange(p.count)
    ix, iy, iz = k % nx, (k // nx) % ny, k // (nx * ny)
    z0 = lower[2] if lower[2] is not None else 0.0
    return np.column_stack([lower[0] + (ix + 0.5) * c, lower[1] + (iy + 0.5) * c,
                            z0 + (iz + 0.5) * c])


def explicit_particles(scene):
    """The hand-placed particles of a scene (``particles.explicit``) as :func:`particles` gives
    them: new writable float64 arrays, masses from ``material.density``."""
    e = scene.particles.explicit
    radius = np.array(e.radius, dtype=float)
    return dict(position=np.array(e.position, dtype=float),
                velocity=np.array(e.velocity, dtype=float),
                angular_velocity=np.array(e.angular_velocity, dtype=float),
                radius=radius, mass=scene.material.density * sphere_volume(radius))


def particles(scene):
    """Initial particles of a scene: a dict of ``position``, ``velocity``,
    ``angular_velocity`` (N, 3) and ``radius``, ``mass`` (N,), float64 contiguous."""
    check_memory(scene)
    p = scene.particles
    if p.explicit is not None:
        return explicit_particles(scene)
    rho = scene.material.density
    rng = np.random.default_rng(p.seed)
    position = grid_centres(scene)
    radius = rng.uniform(p.radius_min, p.radius_max, p.count)
    speed = rng.uniform(0.0, p.max_speed, p.count)
    direction = rng.standard_normal((p.count, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    volume = sphere_volume(radius)
    if p.total_mass is not None:
        rho = p.total_mass / volume.sum()
    return dict(position=position, velocity=speed[:, None] * direction,
                angular_velocity=np.zeros((p.count, 3)), radius=radius, mass=rho * volume)
