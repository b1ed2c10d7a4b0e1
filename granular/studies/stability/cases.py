"""The scenes of the stability suite: stiffness from the paper's material to glass, impacts
at 0.1-20 m/s, undamped and overdamped contacts, friction 0-10, radius ratio 1:10, N = 1 and 2,
a wall driven fast into a packing, and the deep column.

Units: SI (s, m, kg, Pa, 1/s); overlaps are fractions of the smaller radius.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from ...engine.walls import WallSet
from ...model import generate
from ...model.mapping import deep_merge
from ...model.materials import law_coefficients
from ...model.scene import Scene
from ...model.timestep import time_scales
from ..scenes import explicit_scene

FACTOR = 3.0
"""The too-large explicit dt of every case: this many times its stability bound."""
ESCALATE = (3.0, 10.0, 30.0)
"""Factors tried in turn for the forced run until the guard stops it: the bound is
conservative for frictional and stiff scenes (the tangential stiffness is taken at an
overlap of guard.max_overlap_fraction), so 3 x may still run stably."""

_PACKING = {
    "particles": {"count": 24, "total_mass": None, "radius_min": 0.030, "radius_max": 0.035,
                  "cell_size": 0.1},
    "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.3, 0.2, None],
            "walls": ["x_min", "x_max", "y_min", "y_max", "z_min"]},
    "contact": {"friction": 0.3},
    "checkpoint": {"interval": None},
}
R = 0.03


@dataclass
class StabilityCase:
    """A scene of the suite: ``group`` (stiffness, impact, damping, friction, radii, count,
    column, walls), a one-line ``description``, the ``scene``, the run's ``duration`` (s),
    an optional ``particles()`` factory (default: the scene's own particles), a wall to
    place and drive before the run (``(label, velocity)``) and the overlap the closed form
    expects (fraction of the radius; NaN if none)."""
    name: str
    group: str
    description: str
    scene: Scene
    duration: float
    particles: callable = None
    wall: tuple = None
    expected_overlap: float = math.nan
    sample_interval: float = None
    meta: dict = field(default_factory=dict)

    def make_particles(self):
        return self.particles() if self.particles is not None else generate.particles(self.scene)

    def engine(self, scene=None, dt=None, max_energy_jump=None):
        from ...engine.engine import Engine  # numba for the jobs that run a case only
        p = self.make_particles()
        walls = WallSet.of_state(p) if "wall_labels" in p else None
        eng = Engine(scene or self.scene, p, walls, dt=dt,
                              max_energy_jump=max_energy_jump)
        if self.wall is not None:
            eng.place_wall(*self.wall)
        return eng

    def bound(self):
        p = self.make_particles()
        return time_scales(self.scene, p["position"], p["velocity"], p["radius"],
                           p["mass"]).bound


def _scene(overrides, name):
    return Scene.from_mapping(deep_merge(deep_merge(_PACKING, overrides), {"name": name}))


def hooke_peak_overlap(material, m_ij, r_ij, gamma_n, v):
    """Largest overlap (m) of a damped linear impact at approach speed ``v``:
    ``h_max = v/w0 exp(-zeta/sqrt(1-zeta^2) atan(sqrt(1-zeta^2)/zeta))`` (underdamped)."""
    k = law_coefficients(material)[0] * r_ij
    w0 = math.sqrt(k / m_ij)
    zeta = gamma_n / (2.0 * w0)
    if zeta == 0.0:
        return v / w0
    if zeta >= 1.0:
        return math.nan
    s = math.sqrt(1.0 - zeta * zeta)
    return v / w0 * math.exp(-zeta / s * math.atan(s / zeta))


def _impact(target, speed, name):
    gap = 0.001
    contact = {"alpha": 1, "friction": 0.0, "damping_normal": 60.0}
    if target == "wall":
        sc = explicit_scene([[0.2, 0.3, R + gap]], R, [[0.0, 0.0, -speed]], name,
                             box={"lower": [0.0, 0.0, 0.0], "upper": [0.7, 0.6, None],
                                  "walls": ["z_min"]}, contact=contact)
    else:
        sc = explicit_scene([[0.1, 0.2, 0.3], [0.1 + 2 * R + gap, 0.2, 0.3]], R,
                             [[0.5 * speed, 0.0, 0.0], [-0.5 * speed, 0.0, 0.0]], name,
                             contact=contact)
    m = sc.material.density * 4.0 / 3.0 * math.pi * R ** 3
    m_ij, r_ij = (m, R) if target == "wall" else (0.5 * m, 0.5 * R)
    expected = hooke_peak_overlap(sc.material, m_ij, r_ij, 60.0, speed) / R
    where = "a sphere against the floor" if target == "wall" else "two spheres head-on"
    return StabilityCase(name, "impact", f"{where} at {speed:g} m/s (paper material, Hooke, "
                         f"gamma_n = 60 1/s, no gravity)", sc, 0.05, expected_overlap=expected,
                         sample_interval=5e-4)


def _ratio_particles(scene):
    """48 spheres on the grid of ``scene`` with radii spread geometrically over 1:10."""
    def make():
        p = generate.particles(scene)
        rng = np.random.default_rng(3)
        radius = rng.permutation(np.geomspace(0.0035, 0.035, len(p["radius"])))
        p["radius"] = radius
        p["mass"] = scene.material.density * 4.0 / 3.0 * np.pi * radius ** 3
        return p
    return make


def _settled_packing(scene):
    """The packing of ``scene`` settled for 1 s (cached), as a state dict."""
    cache = {}

    def make():
        from ...engine.engine import Engine
        if "state" not in cache:
            eng = Engine(scene, generate.particles(scene))
            eng.run(1.0, 0.01)
            cache["state"] = eng.full_state()
        return dict(cache["state"])
    return make


def cases(duration=0.5):
    """The suite's scenes (excluding the deep column): stiffness from the paper's
    E = 0.3 MPa to glass; impact speeds 0.1-20 m/s against a wall and between spheres; no
    damping and overdamped contacts; mu = 0, 1, 10; radius ratio 1:10; N = 1 and 2; a wall
    driven fast into a settled packing. The packings (24 paper spheres falling about 0.3 m
    into a 0.3 x 0.2 m box, mu = 0.3) run for ``duration`` (s)."""
    out = []
    paper = Scene.from_mapping({})
    m_mean = paper.material.density * 4.0 / 3.0 * math.pi * 0.0325 ** 3
    w0 = math.sqrt(law_coefficients(paper.material)[0] * 0.0325 / m_mean)
    for name, young, nu, rho, text in (
            ("stiffness_paper", 3.0e5, 0.30, 500.0, "paper: E = 0.3 MPa, nu = 0.3, rho = 500"),
            ("stiffness_30MPa", 3.0e7, 0.30, 500.0, "E = 30 MPa, nu = 0.3, rho = 500"),
            ("stiffness_3GPa", 3.0e9, 0.30, 500.0, "E = 3 GPa, nu = 0.3, rho = 500"),
            ("stiffness_glass", 7.0e10, 0.22, 2500.0, "glass: E = 70 GPa, nu = 0.22, rho = 2500")):
        material = {"youngs_modulus": young, "poisson_ratio": nu, "density": rho,
                    "shear_modulus": young / (2.0 * (1.0 + nu))}
        out.append(StabilityCase(name, "stiffness", f"packing settling, {text}",
                                 _scene({"material": material}, name), duration))
    for target in ("wall", "pair"):
        for speed in (0.1, 1.0, 5.0, 20.0):
            out.append(_impact(target, speed, f"impact_{target}_{speed:g}mps"))
    out.append(StabilityCase("undamped", "damping", "packing settling, gamma_n = gamma_t = 0, "
                             "mu = 0 (conservative: B constant)",
                             _scene({"contact": {"friction": 0.0, "damping_normal": 0.0,
                                                 "damping_tangential": 0.0}}, "undamped"),
                             duration))
    for zeta in (5.0, 20.0):
        gamma = 2.0 * zeta * w0
        out.append(StabilityCase(f"overdamped_zeta{zeta:g}", "damping",
                                 f"packing settling, gamma_n = {gamma:.0f} 1/s "
                                 f"({zeta:g} x critical)",
                                 _scene({"contact": {"damping_normal": gamma}},
                                        f"overdamped_zeta{zeta:g}"), duration))
    for mu in (0.0, 1.0, 10.0):
        out.append(StabilityCase(f"friction_mu{mu:g}", "friction",
                                 f"packing settling, mu = {mu:g}",
                                 _scene({"contact": {"friction": mu}}, f"friction_mu{mu:g}"),
                                 duration))
    sc = _scene({"particles": {"count": 48, "radius_min": 0.0035, "radius_max": 0.035}},
                "radius_ratio_10")
    out.append(StabilityCase("radius_ratio_10", "radii", "48 spheres, radii 3.5-35 mm "
                             "(ratio 1:10) in one packing, mu = 0.3", sc, duration,
                             particles=_ratio_particles(sc)))
    one = _scene({"particles": {"count": 1}}, "single_sphere")
    out.append(StabilityCase("single_sphere", "count", "N = 1: a sphere dropped 0.02 m onto "
                             "the floor, mu = 0.3", one, duration))
    two = _scene({"particles": {"count": 2, "max_speed": 0.0}, "box": {"upper": [0.1, 0.1, None]}},
                 "two_spheres")
    out.append(StabilityCase("two_spheres", "count", "N = 2: two spheres stacked in a "
                             "0.1 m column, falling onto the floor", two, duration))
    packing = _scene({}, "fast_wall")
    out.append(StabilityCase("fast_wall", "walls", "settled packing compacted by the top wall "
                             "at 0.5 m/s for 0.04 s (the walls do work)", packing, 0.04,
                             particles=_settled_packing(packing), wall=("z_max", -0.5),
                             sample_interval=1e-3))
    return out


def deep_column_case(count=20000, duration=1.0, footprint=(0.7, 0.6), cell=0.0705):
    """The deep column: ``count`` paper spheres (radii 30-35 mm, density 500) on a tight
    grid of ``cell`` (m) over the paper's ``footprint`` (m), frictionless (the whole weight
    reaches the floor), settling for ``duration`` (s)."""
    name = f"deep_column_N{count}"
    sc = Scene.from_mapping({
        "name": name,
        "particles": {"count": count, "total_mass": None, "radius_min": 0.030,
                      "radius_max": 0.035, "cell_size": cell},
        "box": {"lower": [0.0, 0.0, 0.0], "upper": [footprint[0], footprint[1], None],
                "walls": ["x_min", "x_max", "y_min", "y_max", "z_min"]},
        "contact": {"friction": 0.0},
        "checkpoint": {"interval": None}})
    per_layer = math.floor(footprint[0] / cell + 1e-9) * math.floor(footprint[1] / cell + 1e-9)
    height = math.ceil(count / per_layer) * cell
    return StabilityCase(name, "column", f"deep column: N = {count} on a {cell:g} m grid, "
                         f"{height:.1f} m tall over {footprint[0]:g} x {footprint[1]:g} m, "
                         f"mu = 0, settling for {duration:g} s", sc, duration,
                         sample_interval=0.01, meta={"height": height})
