"""The Janssen columns and what one settled column gives.

Units: SI (m, kg, s, N, Pa, J, kg/m^3).

Each column is measured twice: as settled, and while its bottom is lowered slowly (a few
millimetres at :data:`LOWER_SPEED`), as in the silo experiments that test Janssen's law: the
grains then slide down the walls, which mobilises the wall friction everywhere, as Janssen
assumes. A settled column's friction is mobilised only in part, and by chance.

The particles are the paper's spheres (radii 30-35 mm, density 500 kg/m^3) made ten times
stiffer (E = 3 MPa, G and the damping rates scaled so that the contact's damping ratio is the
paper's): at the paper's 0.3 MPa the bottom of an 8 D column would overlap by a fifth of a
radius, and a bulk density that changes with depth is outside Janssen's assumptions. The
floor has the particles' friction; only the lateral walls change.
"""

import math
from dataclasses import dataclass

import numpy as np

from ...analysis.geometry import sphere_in_box_volume, sphere_volume
from ...engine.runs import compact, settle
from ...model.scene import WALL_LABELS, Scene

PAPER_E = 3.0e5
"""The paper's Young's modulus (Pa), of which the columns take :data:`STIFFER` times."""
STIFFER = 10.0
CELL = 0.0705
"""Generation grid (m): just above the largest diameter, so the column starts low."""
SOLID_FRACTION_GUESS = 0.58
"""Only to size the particle count of a nominal fill height."""
KE_PER_PARTICLE = 5.0e-7
"""Settling threshold per particle (J): the paper scene's 1e-3 J over its 1980 particles."""
LATERAL = ("x_min", "x_max", "y_min", "y_max")
LOWER_SPEED = 0.01
"""Speed (m/s) at which the bottom is lowered, slow against the grains' free fall."""
LOWER_TIME = 0.5
"""How long (s) it is lowered: 5 mm, several times the tangential springs' stretch at the
Coulomb limit."""
LOWER_AVERAGE = 0.4
"""The last fraction of the lowering over which the bottom's load is averaged."""


@dataclass(frozen=True)
class Column:
    """One column: side D (m), nominal fill height in D, lateral wall friction mu_w, the
    particles' friction, and its scene."""
    side: float
    height: float
    wall_friction: float
    particle_friction: float
    scene: Scene


def column(side, height, wall_friction, particle_friction=0.5, seed=1, max_time=20.0):
    """The column of side ``side`` (m) holding about ``height`` D of packing, lateral walls of
    friction ``wall_friction``, settled under the paper's settling rule scaled to its count."""
    mean_volume = sphere_volume(0.0325)
    count = math.ceil(SOLID_FRACTION_GUESS * side ** 3 * height / mean_volume)
    scale = math.sqrt(STIFFER)
    sc = Scene.from_mapping({
        "name": f"janssen_mu{wall_friction:g}_H{height:g}D",
        "particles": {"count": count, "total_mass": None, "radius_min": 0.030,
                      "radius_max": 0.035, "cell_size": CELL, "seed": seed},
        "material": {"youngs_modulus": STIFFER * PAPER_E, "shear_modulus": STIFFER * 1.1e5},
        "contact": {"friction": particle_friction, "damping_normal": 60.0 * scale,
                    "damping_tangential": 10.0 * scale},
        "box": {"lower": [0.0, 0.0, 0.0], "upper": [side, side, None],
                "walls": list(LATERAL) + ["z_min"]},
        "wall_material": {"friction": wall_friction,
                          "per_wall": {"z_min": {"friction": particle_friction}}},
        "settle": {"kinetic_energy_threshold": KE_PER_PARTICLE * count,
                   "energy": "translational", "window": 0.3, "max_time": max_time,
                   "snapshot_times": []},
        "checkpoint": {"interval": None},
    })
    return Column(side, height, wall_friction, particle_friction, sc)


def bulk_density(position, radius, mass, side, top):
    """Bulk density (kg/m^3) of the packing between 10 % and 80 % of its height ``top`` (m):
    the particles' mass inside that slab, each in proportion to its volume there, over the
    slab's volume (away from the floor's and the free surface's layering)."""
    lower, upper = (0.0, 0.0, 0.1 * top), (side, side, 0.8 * top)
    inside = sphere_in_box_volume(position, radius, lower, upper)
    return float((mass * inside / sphere_volume(radius)).sum() / (side * side * 0.7 * top))


def mobilised_friction(state, labels, friction):
    """Force-weighted mobilisation of the friction on walls ``labels``: the sum of the
    contacts' tangential force over the sum of ``friction`` times their normal force (1 at
    the Coulomb limit everywhere, Janssen's assumption); NaN without contacts or friction."""
    second = np.asarray(state["contact_second"])
    force = np.asarray(state["contact_force"])
    tangential = normal = 0.0
    for lb in labels:
        axis = "xyz".index(lb[0])
        on = second == -1 - WALL_LABELS.index(lb)
        fn = np.abs(force[on, axis])
        ft = np.sqrt((force[on] ** 2).sum(axis=1) - fn ** 2)
        tangential += ft.sum()
        normal += fn.sum()
    return float(tangential / (friction * normal)) if friction > 0 and normal > 0 else math.nan


def lowered(col, state, progress_every=30.0):
    """Lower the bottom of the settled column ``col`` (state ``state``) at
    :data:`LOWER_SPEED` for :data:`LOWER_TIME` (:func:`granular.engine.runs.compact` on the
    floor). Returns the bottom's mean load over the last :data:`LOWER_AVERAGE` of it (N) and
    the mobilised wall friction at the end."""
    sc = col.scene.updated({"compact": {"wall": "z_min", "velocity": -LOWER_SPEED,
                                        "duration": LOWER_TIME, "sample_interval": 0.01}})
    res = compact(sc, state, progress_every=progress_every)
    late = res.time >= (1.0 - LOWER_AVERAGE) * LOWER_TIME - 1e-12
    bottom = -float(res.wall_force[late, WALL_LABELS.index("z_min"), 2].mean())
    return bottom, mobilised_friction(res.state, LATERAL, col.wall_friction)


def measure(col, progress_every=30.0):
    """Settle ``col`` (:func:`granular.engine.runs.settle`) and return its measurements: the
    filled mass (kg), the bottom's reaction and the lateral walls' vertical load (N), the
    bulk density (kg/m^3), the fill height M/(rho_b A) and the top (m), the settling time
    (s), the mobilised wall friction and the largest remaining translational energy (J);
    and the bottom's load and the mobilised friction while the bottom is lowered
    (:func:`lowered`)."""
    res = settle(col.scene, progress_every=progress_every)
    s = res.state
    bottom_lowered, mobilised_lowered = lowered(col, s, progress_every)
    g = -float(col.scene.gravity[2])
    pos, radius, mass = s["position"], s["radius"], s["mass"]
    walls = np.asarray(s["wall_force"])
    total = float(mass.sum())
    top = float((pos[:, 2] + radius).max())
    rho = bulk_density(pos, radius, mass, col.side, top)
    return {
        "filled_mass": total,
        "bottom_force": -float(walls[WALL_LABELS.index("z_min"), 2]),
        "lateral_force": -float(sum(walls[WALL_LABELS.index(lb), 2] for lb in LATERAL)),
        "column_weight": total * g,
        "bulk_density": rho,
        "fill_height": total / (rho * col.side ** 2),
        "top": top,
        "settle_time": float(res.time[-1]) if len(res.time) else 0.0,
        "mobilised_friction": mobilised_friction(s, LATERAL, col.wall_friction),
        "final_energy": float(res.translational_energy[-1]) if len(res.time) else math.nan,
        "n_particles": int(len(radius)),
        "bottom_force_lowered": bottom_lowered,
        "mobilised_friction_lowered": mobilised_lowered,
    }
