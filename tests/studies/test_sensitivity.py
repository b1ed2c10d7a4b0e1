"""The sensitivity study (granular.studies.sensitivity): paired shifts in units of the
ensemble's spread, their verdicts, the dataset, the report and the figure."""

import math

import numpy as np
import pytest

from granular.analysis.quantities import FIELD_QUANTITIES, QUANTITIES
from granular.io import datasets
from granular.studies.sensitivity import report, summary
from granular.studies.sensitivity.summary import shift, verdict


def test_a_constant_offset_is_a_shift_of_offset_over_spread_with_no_error():
    """Every seed moved by the same δ: the shift is δ/s_ens exactly and its error zero."""
    base = np.array([1.0, 3.0, 2.0, 6.0, 4.0, 5.0])
    s = base.std(ddof=1)
    got, se = shift(base[:4] + 0.5, base[:4], base)
    assert got == pytest.approx(0.5 / s, rel=1e-12) and se == pytest.approx(0.0, abs=1e-12)
    assert verdict(got, se) == "small"
    assert verdict(*shift(base[:4] + 2 * s, base[:4], base)) == "matters"


def test_pairing_removes_what_the_seeds_share():
    """Shifts are paired by seed: a variant that adds a seed-to-seed noise of its own gets
    its standard error from the differences, not from the seeds' spread."""
    base = np.array([10.0, 20.0, 30.0, 40.0])
    noise = np.array([0.1, -0.1, 0.1, -0.1])
    got, se = shift(base + noise, base, base)
    s = base.std(ddof=1)
    assert got == pytest.approx(0.0, abs=1e-12)
    assert se == pytest.approx(noise.std(ddof=1) / 2 / s, rel=1e-12)
    assert verdict(got, se) == "noise"


def test_undefined_shifts():
    """No spread in the ensemble (a quantity that is 0 for every seed), no pair, one pair."""
    assert all(math.isnan(v) for v in shift([1.0], [0.0], [0.0, 0.0, 0.0]))
    assert all(math.isnan(v) for v in shift([np.nan], [1.0], [1.0, 2.0]))
    got, se = shift([2.0], [1.0], [1.0, 2.0, 3.0])
    assert got == pytest.approx(1.0) and math.isnan(se)
    assert verdict(np.nan, np.nan) == "" and verdict(3.0, np.nan) == "matters"


def _values(rng):
    """Two scenes, a baseline of 6 seeds; a box variant that moves σ33 (Eq. 1) by twice the
    ensemble's spread on seeds 1-3; a radius variant with field quantities only."""
    values, info = {}, {}
    names = [q.name for q in QUANTITIES + FIELD_QUANTITIES]
    base = {(s, k): dict(zip(names, rng.normal(size=len(names)))) for s in ("a", "b")
            for k in range(1, 7)}
    for (scene, seed), got in base.items():
        values[("baseline", scene, seed)] = got
        info[("baseline", scene)] = {"threshold": 1e-3, "energy": "total",
                                     "friction": 0.0 if scene == "a" else 0.3}
    for scene in ("a", "b"):
        spread = np.std([base[scene, k]["eq1_zz"] for k in range(1, 7)], ddof=1)
        for seed in (1, 2, 3):
            moved = dict(base[scene, seed], eq1_zz=base[scene, seed]["eq1_zz"] + 2 * spread)
            values[("box", scene, seed)] = moved
            values[("radius_0.1m", scene, seed)] = {
                q.name: base[scene, seed][q.name] for q in FIELD_QUANTITIES}
        info[("box", scene)] = info[("baseline", scene)]
        info[("radius_0.1m", scene)] = info[("baseline", scene)]
    return values, info


def test_the_dataset_report_and_figure_of_a_known_shift(tmp_path):
    values, info = _values(np.random.default_rng(7))
    ds = summary.sensitivity_dataset(
        values, {"box": ("scene: box", "box.upper = [0.6, 0.7, None]"),
                 "radius_0.1m": ("spheres", "radius 0.1 m")}, ["a", "b"], info)
    datasets.write(ds, tmp_path / "s.nc", "study-sensitivity", {})
    ds = datasets.open_dataset(tmp_path / "s.nc", "study-sensitivity")
    assert list(ds["variant"].values) == ["baseline", "box", "radius_0.1m"]
    sh = ds["shift"].sel(variant="box", quantity="eq1_zz").values
    np.testing.assert_allclose(sh, 2.0, rtol=1e-12)
    np.testing.assert_allclose(ds["shift_se"].sel(variant="box", quantity="eq1_zz"), 0.0,
                               atol=1e-12)
    np.testing.assert_allclose(ds["shift"].sel(variant="box", quantity="eq1_xx"), 0.0,
                               atol=1e-12)
    assert np.isnan(ds["shift"].sel(variant="radius_0.1m", quantity="eq1_zz")).all()
    assert np.isfinite(ds["shift"].sel(variant="radius_0.1m",
                                       quantity="field_sigma1_tilt")).all()
    assert np.isnan(ds["shift"].sel(variant="baseline")).all()
    assert ds["eq1_zz"].attrs["units"] == "Pa"
    md = report.markdown(ds)
    assert "**+2.0 ± 0.0**" in md
    assert "- `box`: σ33 (Eq. 1) (+2.0)" in md
    assert md.count("the lateral walls' share of the weight against the settling") == 1
    from granular.plots.studies import sensitivity
    sensitivity(ds, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 10_000
