"""Closed forms of the study's analytic cases (docs/formulas.md, "Analytic impacts").

Units: SI (m, kg, s, Pa). Contact law as in :mod:`granular.engine.contact`.
"""

import math

from ...model.materials import law_coefficients


def kn_coef(material):
    """(2/3) E/(1 - nu^2) (Pa): Hooke k = kn_coef R_ij, Hertz F = kn_coef sqrt(R_ij) h^1.5."""
    return law_coefficients(material)[0]


def sphere_mass(material, radius):
    """Mass (kg) of a sphere of ``radius`` (m) of the scene's density."""
    return material.density * 4.0 / 3.0 * math.pi * radius ** 3


def hooke_theory(material, m_ij, r_ij, gamma_n):
    """``(t_c, e)`` of a linear spring-dashpot impact (contact ends at h = 0)."""
    omega_d = math.sqrt(kn_coef(material) * r_ij / m_ij - gamma_n ** 2 / 4.0)
    t_c = math.pi / omega_d
    return t_c, math.exp(-gamma_n * t_c / 2.0)


def hertz_theory(material, m_ij, r_ij, v):
    """``(h_max, t_c exact, t_c of the 2.87 formula of docs/formulas.md, "Analytic impacts")``
    of an undamped Hertz impact."""
    from scipy.integrate import quad
    e_star = material.youngs_modulus / (2.0 * (1.0 - material.poisson_ratio ** 2))
    h_max = (15.0 * m_ij * v ** 2 / (16.0 * e_star * math.sqrt(r_ij))) ** 0.4
    # energy: m/2 h'^2 + (2/5)(4/3) E* sqrt(R) h^(5/2) = m v^2/2
    integral = quad(lambda x: 1.0 / math.sqrt(1.0 - x ** 2.5), 0.0, 1.0)[0]
    t_c = 2.0 * integral * h_max / v
    t_c_287 = 2.87 * (m_ij ** 2 / (r_ij * e_star ** 2 * v)) ** 0.2
    return h_max, t_c, t_c_287


def rolling_theory(mu, g, v0, radius, lever):
    """``(t*, v_f)`` of a solid sphere launched sliding at ``v0`` without spin on a floor of
    friction ``mu``, with the contact force acting at ``lever`` below the centre."""
    ratio = 2.5 * lever ** 2 / radius ** 2          # m L^2 / I, I = 2/5 m R^2
    return v0 / (mu * g * (1.0 + ratio)), v0 / (1.0 + 1.0 / ratio)
