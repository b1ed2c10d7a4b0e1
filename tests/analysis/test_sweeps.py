"""Sweep cases and the sweep summary."""

import numpy as np
import pytest
import xarray as xr

from granular.analysis import sweeps
from granular.io import datasets
from granular.model import sweep
from granular.model.scene import Scene


def test_cases_cover_the_grid_with_unique_names():
    """Every friction x count x seed combination is one case with its own name."""
    c = sweep.cases({"friction": [0, 0.3], "count": [100, 200, 400], "seeds": [1, 2]})
    assert len(c) == 12 and len({name for name, *_ in c}) == 12
    assert {(mu, n, s) for _, mu, n, s in c} == {(m, n, s) for m in (0.0, 0.3)
                                                  for n in (100, 200, 400) for s in (1, 2)}


def test_case_scene_scales_radii_to_keep_solid_volume():
    """N changes at fixed total mass; radii and cell scale by (N0/N)^(1/3), so the expected
    solid volume N <R^3> stays and so does the generation column height."""
    base = Scene.from_mapping({})
    sc = sweep.case_scene(base, {"friction": [0.1], "count": [8000]}, 0.1, 8000, 3, "x")
    f = (1980 / 8000) ** (1 / 3)
    assert sc.particles.radius_min == pytest.approx(0.030 * f)
    assert sc.particles.radius_max == pytest.approx(0.035 * f)
    assert sc.particles.cell_size == pytest.approx(0.1 * f)
    assert sc.particles.count == 8000 and sc.particles.seed == 3
    assert sc.contact.friction == 0.1 and sc.particles.total_mass == 143.7
    def r3(p):
        return (p.radius_max ** 4 - p.radius_min ** 4) / (4 * (p.radius_max - p.radius_min))
    assert 8000 * r3(sc.particles) == pytest.approx(1980 * r3(base.particles), rel=1e-12)
    kept = sweep.case_scene(base, {"keep_radii": True}, 0.0, 4000, 1, "y")
    assert kept.particles.radius_min == 0.030 and kept.particles.cell_size == 0.1


def _fake_compaction(tensor, lateral, radius, volume):
    t = np.arange(3.0)
    return xr.Dataset({
        "stress_eq1": (("time", "i", "j"), np.repeat(np.asarray(tensor, float)[None], 3, 0)),
        "lateral_weight_fraction": (("time",), np.full(3, lateral)),
        "radius": (("particle",), np.asarray(radius, float)),
        "box_volume": (("time",), np.array([volume, volume * 0.99, volume * 0.98]))},
        coords={"time": t})


def test_summary_of_known_tensors():
    """Shear magnitude, anisotropy, stress ratio and solid fraction of hand-made tensors."""
    a = _fake_compaction([[-100, 3, 4], [3, -80, 12], [4, 12, -120]], 0.07, [0.1, 0.2], 1.0)
    b = _fake_compaction(-50 * np.eye(3), 0.0, [0.1], 2.0)
    ds = datasets.sweep_summary_dataset(sweeps.summarise([a, b]), [0.3, 0.0], [10, 20], [1, 1])
    np.testing.assert_allclose(ds["shear_stress"], [13.0, 0.0])
    np.testing.assert_allclose(ds["normal_anisotropy"], [40 / 100, 0.0])
    np.testing.assert_allclose(ds["stress_ratio"], [90 / 120, 1.0])
    np.testing.assert_allclose(ds["lateral_weight_fraction"], [0.07, 0.0])
    v = 4 / 3 * np.pi * np.array([0.1 ** 3 + 0.2 ** 3, 0.1 ** 3 / 2])
    np.testing.assert_allclose(ds["solid_fraction"], v)
    assert list(ds["friction"].values) == [0.3, 0.0]


def test_summary_uses_the_symmetric_part():
    """An antisymmetric part (torque imbalance) does not count as shear stress."""
    s = -10 * np.eye(3)
    s[0, 1], s[1, 0] = 5.0, -5.0
    summary = sweeps.summarise([_fake_compaction(s, 0, [0.1], 1.0)])
    assert float(summary["shear_stress"][0]) == 0.0
