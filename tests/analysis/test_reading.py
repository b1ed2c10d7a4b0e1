"""The table's section "Reading" (granular.analysis.reading) on small synthetic datasets whose
reading is known: which quantities lie outside, which study explains each, how many are
expected outside by chance, the quartiles of a bimodal ensemble, and a study's dataset that
lacks a variable."""

import numpy as np
import pytest
import xarray as xr

from granular.analysis import reading
from granular.analysis.quantities import QUANTITIES

DRAWS = 500

LOW = np.array([-1550.0, -1545.0, -1555.0, -1548.0, -1552.0])
HIGH = np.array([-1650.0, -1645.0, -1655.0])
SIGMA11 = np.concatenate([LOW[:2], HIGH[:1], LOW[2:4], HIGH[1:], LOW[4:]])
"""Scene a's sigma_11 (Pa): two modes, five members near -1550 and three near -1650."""

MODE = (SIGMA11 < -1600).astype(float)


def _ensemble(sigma11=-1658.0):
    """Scene a (8 seeds) and b (its first 4): every quantity spread evenly about 1 (sigma_11 of
    a: :data:`SIGMA11`); the paper's values of a: sigma_11 ``sigma11`` (outside; -1658 is 1.6
    of the compressive mode's spreads beyond its mean), sigma_22 inside, sigma_13 = sigma_31 and the
    strain and the largest equilibrium error outside; of b: the share outside, sigma_33
    inside."""
    seeds = np.arange(1, 9)
    even = np.linspace(0.5, 1.5, 8)
    data, papers = {}, {q.name: [np.nan, np.nan] for q in QUANTITIES}
    for q in QUANTITIES:
        a = SIGMA11 if q.name == "eq1_xx" else even
        b = np.concatenate([even[:4], [np.nan] * 4])
        data[q.name] = (("scene", "seed"), np.stack([a, b]))
    data["eq1_zx"] = data["eq1_xz"]             # one value per member, as Eq. 1's are
    papers["eq1_xx"][0] = sigma11
    papers["eq1_yy"][0] = 1.0
    papers["eq1_xz"][0] = papers["eq1_zx"][0] = 2.0
    papers["vertical_strain"][0] = 1.6
    papers["equilibrium_error_max"][0] = 3.0
    papers["lateral_weight_fraction"][1] = 2.0
    papers["eq1_zz"][1] = 0.7
    data.update({f"paper_{k}": ("scene", v) for k, v in papers.items()})
    data["reference"] = ("scene", np.array(["mu0", "mu0.3"], dtype=object))
    return xr.Dataset(data, coords={"scene": ["a", "b"], "seed": seeds})


def _box_fit(clear, strain_residual=-0.5, reason=""):
    """A box fit of a's strain (its model at the fitted box ``strain_residual`` of s from the
    paper) and sigma_11 (3 s away), with the verdict ``clear``."""
    ds = xr.Dataset(
        {"prediction": (("observable", "at"), [[1.2, 1.55], [-1600.0, -1700.0]]),
         "prediction_se": (("observable", "at"), [[0.01, 0.02], [5.0, 10.0]]),
         "residual": (("observable", "at"), [[-4.0, strain_residual], [2.0, 3.0]]),
         "fitted_area": 0.41, "fitted_area_se": 0.0025, "fitted_aspect": 2.0,
         "fitted_aspect_se": 0.5, "today_area": 0.42, "today_aspect": 7 / 6,
         "clear": int(clear), "verdict_reasons": reason},
        coords={"observable": ["a:vertical_strain", "a:eq1_xx"], "at": ["today", "fitted"]})
    ds.encoding["source"] = "/runs/studies/box_fit.nc"
    return ds


def _structure():
    ds = xr.Dataset({"mode": (("scene", "seed"), [MODE, np.full(8, np.nan)]),
                     **{k: (("scene", "seed"), [SIGMA11 if k == "eq1_xx" else np.linspace(
                         -1560, -1540, 8), np.full(8, np.nan)])
                        for k in ("eq1_xx", "eq1_yy", "eq1_zz")}},
                    coords={"scene": ["a", "b"], "seed": np.arange(1, 9)})
    ds.encoding["source"] = "/runs/studies/structure.nc"
    return ds


def _wall_share(shift, se):
    """Scene b's share under this project's law (its members) and two more laws: ``lawA``
    with members around the paper's 2.0 and paired difference ``shift`` ± ``se``, ``lawB``
    unmoved."""
    names = [q.name for q in QUANTITIES]
    share = np.array([[0.5, 0.8, 1.1, 1.4], [1.6, 1.9, 2.2, 2.5], [0.5, 0.8, 1.1, 1.4]])
    d = np.full((3, 1, len(names)), np.nan)
    s = np.full_like(d, np.nan)
    k = names.index("lateral_weight_fraction")
    d[1:, 0, k], s[1:, 0, k] = (shift, 0.1), (se, 0.5)
    ds = xr.Dataset({"lateral_weight_fraction": (("tangential", "scene", "seed"), share[:, None]),
                     "difference": (("tangential", "scene", "quantity"), d),
                     "difference_se": (("tangential", "scene", "quantity"), s)},
                    coords={"tangential": ["granular", "lawA", "lawB"], "scene": ["b"],
                            "seed": [1, 2, 3, 4], "quantity": names})
    ds.attrs.update(significant=2.0, matters=1.0)
    ds.encoding["source"] = "/runs/studies/wall_share.nc"
    return ds


def _bullet(text, symbol):
    """The bullet of the quantity ``symbol``."""
    lines = [ln for ln in text.splitlines() if ln.startswith(f"- **{symbol}")]
    assert len(lines) == 1, (symbol, lines)
    return lines[0]


def _scene(text, scene):
    return text.split(f"### {scene}\n")[1].split("\n### ")[0]


def test_chance_of_a_new_draw_outside_the_range():
    assert reading.chance_outside(8) == pytest.approx(2 / 9)
    assert reading.expected_outside([8] * 25) == pytest.approx(50 / 9)
    assert reading.expected_outside([8, 8, 4]) == pytest.approx(4 / 9 + 2 / 5)


def test_quartiles_of_a_bimodal_ensemble():
    """Linear between the ordered members: -1655, -1650, -1645, -1555, -1552, -1550, -1548,
    -1545; positions 1.75, 3.5 and 5.25."""
    q1, median, q3 = reading.quartiles(np.append(SIGMA11, np.nan))
    assert median == pytest.approx(-1553.5)
    assert q1 == pytest.approx(-1650 + 0.75 * 5)
    assert q3 == pytest.approx(-1550 + 0.25 * 2)
    assert np.isnan(reading.quartiles([np.nan])).all()


def test_each_quantity_outside_is_read_by_its_study():
    studies = {"box_fit": _box_fit(clear=True), "structure": _structure(),
               "wall_share": _wall_share(shift=3.0, se=0.5)}
    text = reading.markdown(_ensemble(), studies, draws=DRAWS)
    a, b = _scene(text, "a"), _scene(text, "b")
    # the strain: the fitted box is consistent with the paper and the verdict clear
    strain = _bullet(a, "vertical strain")
    assert "(model − paper)/s = -0.5" in strain and "explained by the box fit." in strain
    # sigma_11: not the box (3 s away), but the compressive mode (z = -8/5) of a real split
    sxx = _bullet(a, "σ11 (Eq. 1)")
    assert "box fit" in sxx and "not consistent" in sxx
    assert "nearer the more compressive mode, z = -1.6" in sxx
    assert "5 members less compressive, 3 more" in sxx and "-1550.0 and -1650.0 Pa" in sxx
    assert "explained by the structure." in sxx
    # sigma_13 and sigma_31: the same members, one bullet, no study addresses them
    shear = _bullet(a, "σ13 (Eq. 1) and σ31 (Eq. 1)")
    assert "none of the studies explains it" in shear and "structure" not in shear
    assert "above every member's" in _bullet(a, "largest equilibrium error")
    assert not [ln for ln in a.splitlines() if ln.startswith("- **σ22")]    # inside
    # the share: lawA moves it toward the paper beyond 2 standard errors and reaches it
    share = _bullet(b, "lateral-wall share")
    assert "beyond 2 standard errors toward the paper: lawA" in share
    assert "members' range of lawA" in share and "explained by the wall share." in share
    assert "Studies not run" not in text


def test_a_paper_value_beyond_both_modes_is_not_explained_by_them():
    """-1670 Pa: 4 of the compressive mode's spreads beyond its mean."""
    text = reading.markdown(_ensemble(sigma11=-1670.0), {"structure": _structure()},
                            draws=DRAWS)
    sxx = _bullet(text, "σ11 (Eq. 1)")
    assert "z = -4.0" in sxx and "none of the studies explains it" in sxx


def test_a_consistent_box_that_is_not_clear_is_not_settled():
    reason = "the fitted box lies outside the grid of boxes run (an extrapolation)"
    studies = {"box_fit": _box_fit(clear=False, reason=reason),
               "wall_share": _wall_share(shift=0.5, se=0.5)}
    text = reading.markdown(_ensemble(), studies, draws=DRAWS)
    assert f"its evidence is not clear: {reason}." in text
    assert "area 0.4100 ± 0.0025 m² (today's 0.4200 m²)" in text
    assert "consistent with the box fit, but not settled" in _bullet(text, "vertical strain")
    share = _bullet(text, "lateral-wall share")
    assert "none beyond 2 standard errors" in share
    assert "none of the studies explains it" in share
    assert "Studies not run (off in the config" in text and ": structure." in text


def test_box_far_from_the_paper_explains_nothing():
    text = reading.markdown(_ensemble(), {"box_fit": _box_fit(True, strain_residual=2.5)},
                            draws=DRAWS)
    strain = _bullet(text, "vertical strain")
    assert "not consistent" in strain and "none of the studies explains it" in strain


def test_outside_against_chance():
    """8 comparisons (6 of a's 8 seeds, 2 of b's 4), 6 outside; expected 6 x 2/9 + 2 x 2/5;
    counting sigma_13 and sigma_31 once: 5 of 7, expected 5 x 2/9 + 2 x 2/5."""
    text = reading.markdown(_ensemble(), {}, draws=DRAWS)
    chance = text.split("### Chance\n")[1].split("###")[0]
    assert "Of the 8 quantities compared, 6 lie outside, against 2.1 expected" in chance
    assert "22% for n = 8" in chance and "40% for n = 4" in chance
    assert "none with the other 6" in chance
    assert "5 of 7 outside, against 1.9 expected" in chance
    assert "Studies not run (off in the config: studies.enabled, studies.<name>.enabled): " \
           "box fit, structure, wall share." in text


def test_the_medians_and_quartiles_table():
    text = reading.markdown(_ensemble(), {}, draws=DRAWS)
    row = [ln for ln in text.splitlines() if ln.startswith("| a | σ11 (Eq. 1) |")]
    assert row == ["| a | σ11 (Eq. 1) | Pa | -1553.5 | -1646.2 – -1549.5 | -1658.0 |"]


@pytest.mark.parametrize("study, dataset, variable", [
    ("structure", _structure, "mode"),
    ("box_fit", lambda: _box_fit(True), "verdict_reasons"),
    ("wall_share", lambda: _wall_share(0.0, 1.0), "difference_se"),
])
def test_a_study_dataset_without_a_variable_names_the_file_and_the_variable(study, dataset,
                                                                            variable):
    ds = dataset().drop_vars(variable)
    with pytest.raises(reading.ReadingError) as info:
        reading.markdown(_ensemble(), {study: ds}, draws=DRAWS)
    message = str(info.value)
    assert f"/runs/studies/{study}.nc" in message and repr(variable) in message
    assert ", ".join(reading.NEEDS[study]) in message


def test_a_missing_attribute_and_an_unknown_study_are_named():
    ds = _wall_share(0.0, 1.0)
    del ds.attrs["significant"]
    with pytest.raises(reading.ReadingError, match="no attribute 'significant'"):
        reading.check("wall_share", ds)
    with pytest.raises(reading.ReadingError, match="no study 'engines'.*box_fit, structure"):
        reading.check("engines", ds)
