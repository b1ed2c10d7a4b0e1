"""Janssen's fit against columns made from Janssen's own formula (granular.analysis.janssen).

The columns' bottom weights are computed here from W = rho_b g A lambda (1 - exp(-H/lambda)),
lambda = D/(4 mu_w K), for a chosen K; the fit, which works in masses, must give that K back.
"""

import math

import numpy as np
import pytest

from granular.analysis.janssen import apparent_mass, fit, saturation_fraction

D, RHO, G = 0.4, 600.0, 9.81


def columns(k, mu_w, heights, noise=0.0, seed=0):
    """Filled masses and apparent masses (kg) of columns of ``heights`` (m)."""
    lam = D / (4.0 * mu_w * k)
    h = np.asarray(heights, float)
    bottom = RHO * G * D * D * lam * (1.0 - np.exp(-h / lam))
    rng = np.random.default_rng(seed)
    return RHO * D * D * h, bottom / G * (1.0 + noise * rng.standard_normal(len(h)))


@pytest.mark.parametrize("k, mu_w", [(0.4, 0.1), (0.6, 0.3), (0.5, 0.5)])
def test_the_fit_gives_back_the_stress_ratio_of_exact_columns(k, mu_w):
    """Exact Janssen columns from 1 D to 8 D: K, lambda and m_s = rho_b A lambda recovered."""
    filled, apparent = columns(k, mu_w, D * np.array([1, 2, 4, 6, 8]))
    f = fit(filled, apparent, [RHO] * 5, D, mu_w)
    lam = D / (4.0 * mu_w * k)
    assert f.k == pytest.approx(k, rel=1e-6)
    assert f.length == pytest.approx(lam, rel=1e-6)
    assert f.saturation_mass == pytest.approx(RHO * D * D * lam, rel=1e-6)
    assert f.misfit < 1e-6


def test_noisy_columns_give_k_within_its_standard_error():
    """With 1 % scatter on the apparent masses of eight columns, K lies within 2 of its
    standard errors of the true value in at least 85 % of 200 draws (92 % for a Student t of
    7 degrees of freedom; a standard error too small by a factor 1.5 would cover about 79 %)."""
    hits = 0
    for seed in range(200):
        filled, apparent = columns(0.5, 0.3, D * np.arange(1, 9), 0.01, seed)
        f = fit(filled, apparent, [RHO] * 8, D, 0.3)
        hits += abs(f.k - 0.5) < 2.0 * f.k_se
    assert hits >= 170


def test_the_limits_of_janssens_law():
    """A shallow fill weighs on the bottom hydrostatically; a deep one saturates at m_s."""
    m_s = 10.0
    assert apparent_mass(1e-4, m_s) == pytest.approx(1e-4, rel=1e-4)
    assert apparent_mass(1e3, m_s) == pytest.approx(m_s, rel=1e-12)
    assert saturation_fraction(m_s * math.log(2.0), m_s) == pytest.approx(0.5, rel=1e-12)
    with pytest.raises(ValueError, match="at least 2 columns"):
        fit([1.0], [1.0], [RHO], D, 0.3)
