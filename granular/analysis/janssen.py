"""Janssen's saturation of the weight on a silo's bottom, and its fit to a series of columns
(the study is :mod:`granular.studies.janssen`).

Units: kg for masses, m for lengths, kg/m^3 for the bulk density; K is dimensionless.

Janssen: a column of side D and cross-section A = D^2 filled to H carries on its bottom
``W = rho_b g A lambda (1 - exp(-H/lambda))`` with ``lambda = D/(4 mu_w K)``; in masses,
``M_app = m_s (1 - exp(-M/m_s))`` with the filled mass ``M = rho_b A H`` and the saturation
mass ``m_s = rho_b A lambda``.
"""

import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import curve_fit


class JanssenFit(NamedTuple):
    """The fit of one wall friction: the saturation mass ``m_s = rho_b A lambda`` (kg) and its
    standard error, Janssen's length lambda (m), the wall-stress ratio K and their standard
    errors, and the fit's largest relative misfit of an apparent mass."""
    saturation_mass: float
    saturation_mass_se: float
    length: float
    length_se: float
    k: float
    k_se: float
    misfit: float


def apparent_mass(filled, saturation):
    """Janssen's apparent mass (kg) of a filled mass ``filled`` (kg):
    ``m_s (1 - exp(-M/m_s))``."""
    return saturation * -np.expm1(-np.asarray(filled, float) / saturation)


def fit(filled, apparent, bulk_density, side, wall_friction):
    """Fit :func:`apparent_mass` to columns of filled masses ``filled`` and apparent masses
    ``apparent`` (kg, bottom reaction / g), then ``lambda = m_s/(rho_b D^2)`` and
    ``K = D/(4 mu_w lambda)`` with the columns' bulk densities ``bulk_density`` (their mean;
    its standard error enters K's). Least squares on relative residuals; the standard error
    of m_s is scaled by the fit's own scatter. Needs at least two columns."""
    filled, apparent = np.asarray(filled, float), np.asarray(apparent, float)
    if len(filled) < 2:
        raise ValueError(f"Janssen's fit needs at least 2 columns, got {len(filled)}")
    # relative residuals: a column's scatter grows with its load
    popt, pcov = curve_fit(apparent_mass, filled, apparent, p0=[2.0 * apparent.max()],
                           sigma=apparent, bounds=(1e-12 * apparent.max(), np.inf))
    m_s, m_se = float(popt[0]), float(math.sqrt(pcov[0, 0]))
    rho = np.asarray(bulk_density, float)
    rho_mean = float(rho.mean())
    rho_se = float(rho.std(ddof=1) / math.sqrt(len(rho))) if len(rho) > 1 else 0.0
    area = side * side
    length = m_s / (rho_mean * area)
    rel = math.hypot(m_se / m_s, rho_se / rho_mean)
    k = side / (4.0 * wall_friction * length)
    misfit = float(np.max(np.abs(apparent_mass(filled, m_s) / apparent - 1.0)))
    return JanssenFit(m_s, m_se, length, length * rel, k, k * rel, misfit)


def saturation_fraction(filled, saturation):
    """How far a column of filled mass ``filled`` is saturated: ``1 - exp(-M/m_s)``."""
    return float(-math.expm1(-filled / saturation))
