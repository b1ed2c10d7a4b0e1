"""The contact law's coefficients of a scene: between two particles, and between a particle and
each wall, whose material may differ (docs/physics.md, "Wall materials").

Units: Pa for the coefficients, 1/s for the damping rates, the friction coefficient without
unit. The paper's law (Eq. 5) written with effective moduli of two materials i and j:

    F_n^e = (4/3) E* R_ij^(2-alpha) h^alpha,   1/E* = (1-nu_i^2)/E_i + (1-nu_j^2)/E_j
    k_t   = (16/3) G* sqrt(R_ij h),            1/G* = (2-nu_i)/G_i + (2-nu_j)/G_j

A rigid wall adds 0 to both sums. For two particles of the one material this is
``kn = (2/3) E/(1-nu^2)`` and ``kt = (8/3) G/(2-nu)``, the form the kernels have always used
(:func:`law_coefficients`). A wall whose material the scene leaves as the particles' (no
modulus given, not rigid) takes exactly those two numbers, so that it is today's wall to the
last bit; its damping rates and friction coefficient are the particles' unless the scene gives
the wall its own (they are the rates and cap of the particle-wall contacts).
"""

from typing import NamedTuple


class Coefficients(NamedTuple):
    """The constants of one kind of contact: ``kn``, ``kt`` (Pa), the damping rates
    ``gamma_n``, ``gamma_t`` (1/s) and the friction coefficient ``mu``."""
    kn: float
    kt: float
    gamma_n: float
    gamma_t: float
    mu: float


_MODULI = ("youngs_modulus", "poisson_ratio", "shear_modulus")
_RATES = ("friction", "damping_normal", "damping_tangential")


def law_coefficients(material):
    """``(kn, kt)`` in Pa of two particles of ``material``: ``(2/3) E/(1-nu^2)`` and
    ``(8/3) G/(2-nu)`` (Eq. 5)."""
    nu = material.poisson_ratio
    return (2.0 / 3.0 * material.youngs_modulus / (1.0 - nu * nu),
            8.0 / 3.0 * material.shear_modulus / (2.0 - nu))


def pair_coefficients(scene):
    """:class:`Coefficients` of the contacts between two particles of ``scene``."""
    kn, kt = law_coefficients(scene.material)
    c = scene.contact
    return Coefficients(kn, kt, c.damping_normal, c.damping_tangential, c.friction)


def wall_properties(scene, label):
    """The wall material of wall ``label`` as a dict of the keys of
    :class:`granular.model.scene.WallMaterial`, the wall's own override over the scene's wall
    material; None where both leave a key to the particles (``rigid`` is a bool)."""
    wm = scene.wall_material
    own = getattr(wm.per_wall, label)
    out = {}
    for key in _MODULI + _RATES + ("rigid",):
        value = getattr(own, key) if own is not None else None
        out[key] = getattr(wm, key) if value is None else value
    out["rigid"] = bool(out["rigid"])
    return out


def wall_coefficients(scene, label):
    """:class:`Coefficients` of the contacts between a particle of ``scene`` and wall
    ``label`` (one of :data:`granular.model.scene.WALL_LABELS`)."""
    w = wall_properties(scene, label)
    pair = pair_coefficients(scene)
    rates = [pair.gamma_n if w["damping_normal"] is None else w["damping_normal"],
             pair.gamma_t if w["damping_tangential"] is None else w["damping_tangential"],
             pair.mu if w["friction"] is None else w["friction"]]
    if not w["rigid"] and all(w[k] is None for k in _MODULI):
        return Coefficients(pair.kn, pair.kt, *rates)
    m = scene.material
    e, nu, g = (m.youngs_modulus if w["youngs_modulus"] is None else w["youngs_modulus"],
                m.poisson_ratio if w["poisson_ratio"] is None else w["poisson_ratio"],
                m.shear_modulus if w["shear_modulus"] is None else w["shear_modulus"])
    nu_p = m.poisson_ratio
    inv_e = (1.0 - nu_p * nu_p) / m.youngs_modulus + (0.0 if w["rigid"] else (1.0 - nu * nu) / e)
    inv_g = (2.0 - nu_p) / m.shear_modulus + (0.0 if w["rigid"] else (2.0 - nu) / g)
    return Coefficients(4.0 / 3.0 / inv_e, 16.0 / 3.0 / inv_g, *rates)


def describe_wall(scene, label):
    """A few words on wall ``label``'s material, for messages: 'rigid', 'E = 2e+11 Pa, mu =
    0.2', or 'the particles' material'."""
    w = wall_properties(scene, label)
    parts = ["rigid"] if w["rigid"] else []
    names = {"youngs_modulus": "E", "poisson_ratio": "nu", "shear_modulus": "G",
             "friction": "mu", "damping_normal": "gamma_n", "damping_tangential": "gamma_t"}
    parts += [f"{names[k]} = {w[k]:g}" for k in names
              if w[k] is not None and not (w["rigid"] and k in _MODULI)]
    return ", ".join(parts) if parts else "the particles' material"
