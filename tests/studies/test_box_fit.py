"""The box fit (granular.studies.box_fit) on synthetic ensembles whose box is known: the
means follow a physical model of the box (strain proportional to the area, stresses to the
weight over it, sigma_11 and sigma_22 apart by the aspect), the members scatter about them;
the fit returns the paper's box within its uncertainty, which grows with the noise; the
plan runs the members the config asks for and refuses what it cannot fit, naming the key."""

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml
from snakemake.utils import update_config, validate

from granular.io import datasets
from granular.pipeline.plan import ConfigError, plan
from granular.plots.studies import box_fit as figure
from granular.studies.box_fit import report, summary

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = str(ROOT / "workflow" / "schemas" / "config.schema.yaml")
DEFAULT = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
BOXES = {"0.7x0.6": (0.7, 0.6), "0.683x0.586": (0.683, 0.586), "0.717x0.614": (0.717, 0.614),
         "0.748x0.561": (0.748, 0.561), "0.648x0.648": (0.648, 0.648), "0.6x0.7": (0.6, 0.7),
         "0.64x0.64": (0.64, 0.64)}
SCENES = ("paper_mu0", "paper_mu0.3")
FITTED = ["vertical_strain", "eq1_xx", "eq1_yy", "eq1_zz", "lateral_weight_fraction"]
SPREAD = {"vertical_strain": 6e-5, "eq1_xx": 40.0, "eq1_yy": 40.0, "eq1_zz": 20.0,
          "lateral_weight_fraction": 0.02}
"""One packing's spread of each quantity (about this project's ensembles')."""


def means(scene, area, aspect):
    """The synthetic ensembles' means in a box: strain -travel/H with H = V/(phi A), stresses
    about the weight over the area, sigma_11 and sigma_22 apart by ln aspect."""
    mu = scene.endswith("0.3")
    w = -1600.0 * 0.42 / area
    tilt = 0.3 * np.log(aspect / (7 / 6))
    return {"vertical_strain": -(0.0088 if mu else 0.0094) * area / 0.42,
            "eq1_zz": w * (0.97 if mu else 1.0), "eq1_xx": w * (0.8 if mu else 0.98) * (1 + tilt),
            "eq1_yy": w * (0.8 if mu else 0.98) * (1 - tilt),
            "lateral_weight_fraction": (0.06 + 0.2 * np.log(area / 0.42)) if mu else 0.0,
            "solid_fraction": 0.60 if mu else 0.64}


def ensembles(rng, noise=1.0, today_seeds=8, seeds=4):
    values = {}
    for b, (lx, ly) in BOXES.items():
        for scene in SCENES:
            m = means(scene, lx * ly, lx / ly)
            for seed in range(1, 1 + (today_seeds if b == "0.7x0.6" else seeds)):
                values[(b, scene, seed)] = {
                    q: v + noise * rng.normal(0.0, SPREAD.get(q, 0.0)) for q, v in m.items()}
    return values


def papers(area, aspect, rng=None, noise=1.0):
    """The paper's values at a box: the means, plus one packing's scatter when ``rng``."""
    out = {}
    for scene in SCENES:
        for q, v in means(scene, area, aspect).items():
            out[(scene, q)] = v + (noise * rng.normal(0.0, SPREAD[q]) if rng and q in SPREAD
                                   else 0.0)
        out[(scene, "lateral_weight_fraction")] = out[(scene, "lateral_weight_fraction")] \
            if scene.endswith("0.3") else np.nan
    return out


TRUE = (0.41, 1.25)
"""The paper's box of the synthetic tests: area (m2) and aspect."""


def fitted(noise, seed):
    rng = np.random.default_rng(seed)
    ds = summary.box_fit_dataset(ensembles(rng, noise), BOXES, "0.7x0.6",
                                 papers(*TRUE, rng, noise), FITTED)
    return ds


def test_the_fit_recovers_the_paper_box_within_its_uncertainty():
    """Over 20 synthetic worlds the fitted area and aspect lie within 3 of their standard
    errors of the true box, within 1 in about two thirds of them; chi2 per degree of freedom
    averages about 1."""
    pulls, chi2 = [], []
    for seed in range(20):
        ds = fitted(1.0, seed)
        pulls.append([(float(ds["fitted_area"]) - TRUE[0]) / float(ds["fitted_area_se"]),
                      (float(ds["fitted_aspect"]) - TRUE[1]) / float(ds["fitted_aspect_se"])])
        chi2.append(float(ds["chi2_min"]) / int(ds["fit_dof"]))
    pulls = np.abs(np.array(pulls))
    assert (pulls < 3).all(), pulls
    assert 0.45 <= (pulls < 1).mean() <= 0.9
    assert 0.5 < np.mean(chi2) < 1.6
    ds = fitted(1.0, 0)
    assert int(ds["fit_dof"]) == 9 - 2 and len(ds["observable"]) == 9
    assert "paper_mu0:lateral_weight_fraction" not in ds["observable"].values
    lx, ly = summary.sides(float(ds["fitted_area"]), float(ds["fitted_aspect"]))
    assert (float(ds["fitted_lx"]), float(ds["fitted_ly"])) == pytest.approx((lx, ly))


def test_the_models_find_the_physics_of_the_box():
    """Noise-free members: the strain's d ln|q|/d ln A is +1, sigma_33's -1 (to the models'
    linearisation), no spread; the paper at today's box fits today's box."""
    rng = np.random.default_rng(1)
    ds = summary.box_fit_dataset(ensembles(rng, 1e-6), BOXES, "0.7x0.6",
                                 papers(0.42, 0.7 / 0.6), FITTED)
    b = ds["coefficient_value"]
    for o, expected in (("paper_mu0:vertical_strain", 1.0), ("paper_mu0.3:eq1_zz", -1.0)):
        el = float(b.sel(observable=o, coefficient="ln_area")
                   / b.sel(observable=o, coefficient="intercept"))
        assert el == pytest.approx(expected, abs=0.03)
    np.testing.assert_allclose(ds["fit_theta"].values, 0.0, atol=2e-3)
    assert float(ds["delta_chi2"]) < 0.1
    assert int(ds["clear"]) == 0 and "not excluded" in str(ds["verdict_reasons"].values)


def test_the_uncertainty_scales_with_the_noise():
    """The members' and the paper's scatter halved and doubled: the fitted box's standard
    errors follow, in proportion."""
    se = {n: np.array([float(fitted(n, 3)[k]) for k in ("fitted_area_se", "fitted_aspect_se")])
          for n in (0.5, 1.0, 2.0)}
    np.testing.assert_allclose(se[0.5] / se[1.0], 0.5, rtol=0.1)
    np.testing.assert_allclose(se[2.0] / se[1.0], 2.0, rtol=0.1)


def test_a_distant_box_is_clear_and_the_report_and_figure_say_so(tmp_path):
    """A paper box 2.4 % smaller in area and of aspect 1.25: today's box is excluded, the
    observables agree, the report says the evidence is clear and that the default is not
    changed; every number of its table is the dataset's."""
    ds = fitted(1.0, 5)
    datasets.write(ds, tmp_path / "b.nc", "study-box-fit", {})
    ds = datasets.open_dataset(tmp_path / "b.nc", "study-box-fit")
    assert int(ds["clear"]) == 1 and str(ds["verdict_reasons"].values) == ""
    md = report.markdown(ds)
    assert "The evidence is clear" in md and "does not change the default box" in md
    assert f"Lx = {float(ds['fitted_lx']):.3f} ± {float(ds['fitted_lx_se']):.3f} m" in md
    assert f"χ² = {float(ds['chi2_min']):.1f} for 7 degrees of freedom" in md
    row = next(line for line in md.splitlines()
               if line.startswith("| paper_mu0.3:eq1_zz | ") and "Pa |" in line)
    r = ds["residual"].sel(observable="paper_mu0.3:eq1_zz").values
    assert row.endswith(f"| {r[0]:+.1f} | " + row.split(" | ")[-2] + f" | {r[1]:+.1f} |")
    assert "| 0.7x0.6 (today's) | 0.700 × 0.600 | 0.4200 | 1.167 | 8, 0.640 | 8, 0.600 |" in md
    figure(ds, tmp_path / "b.png")
    assert (tmp_path / "b.png").stat().st_size > 10_000


def test_disagreeing_observables_are_not_clear():
    """The paper's sigma_33 at mu = 0.3 from a box 10 % larger than its strains say: the
    observables disagree (P < 0.05), the verdict names it and the default stays."""
    rng = np.random.default_rng(7)
    paper = papers(*TRUE, rng)
    paper[("paper_mu0.3", "eq1_zz")] = means("paper_mu0.3", 0.46, TRUE[1])["eq1_zz"]
    ds = summary.box_fit_dataset(ensembles(rng), BOXES, "0.7x0.6", paper, FITTED)
    assert float(ds["p_value"]) < summary.P_CONSISTENT and int(ds["clear"]) == 0
    assert float(ds["scale_factor"]) > 1
    md = report.markdown(ds)
    assert "do not agree on one box" in md and "today's default box stays" in md


# ---------------------------------------------------------------------------- the plan


def check(change=None):
    cfg = copy.deepcopy(DEFAULT)
    if change:
        update_config(cfg, change)
    validate(cfg, SCHEMA)
    return plan(cfg)


def test_the_plan_runs_each_box_on_the_first_seeds_and_shares_equal_boxes():
    """The default grid: six boxes besides today's, each on seeds 1-4 of both table scenes;
    today's box is the scenes' ensembles, the sensitivity study's two boxes are its members;
    the study reads every member's compaction and the paper's values."""
    p = check()
    fit = p.box_fit
    assert fit.scenes == p.table and fit.seeds == 4 and fit.today == "0.7x0.6"
    assert list(fit.boxes) == ["0.7x0.6", "0.683x0.586", "0.717x0.614", "0.748x0.561",
                               "0.648x0.648", "0.6x0.7", "0.64x0.64"]
    assert fit.members["0.7x0.6"]["paper_mu0"] == p.members["paper_mu0"]
    key = fit.members["0.683x0.586"]["paper_mu0.3"][3]
    assert key == "studies/box_fit/0.683x0.586/paper_mu0.3/s3"
    scene = p.scenes[key]
    assert scene.box.upper[:2] == (0.683, 0.586) and scene.particles.seed == 3
    assert scene.contact.friction == 0.3 and p.owner(key, "initial") == key
    shared = fit.members["0.6x0.7"]["paper_mu0"][2]
    assert p.owner(shared, "compaction") == "studies/sensitivity/box_0.6x0.7/paper_mu0/s2"
    new = {p.owner(k, "compaction") for by in fit.members.values() for seeds in by.values()
           for k in seeds.values() if p.owner(k, "compaction").startswith("studies/box_fit/")}
    assert len(new) == 4 * 2 * 4
    inputs = p.inputs("study-box-fit")
    table = DEFAULT["scenes"]["paper_mu0"]["seeds"]          # today's box: the table's members
    assert len(inputs["compaction"]) == 2 * table + 6 * 2 * 4
    assert inputs["reference"] == "results/paper_reference.nc"
    params = p.params("study-box-fit")
    assert params["runs"][0] == ["0.7x0.6", "paper_mu0", 1] and params["today"] == "0.7x0.6"
    assert params["references"] == {"paper_mu0": "mu0", "paper_mu0.3": "mu0.3"}
    assert params["quantities"] == FITTED
    assert ("study-box-fit", {}) in p.jobs()


def test_the_config_chooses_the_boxes_seeds_scenes_and_quantities():
    p = check({"studies": {"box_fit": {"seeds": 2, "scenes": ["paper_mu0.3"],
                                       "boxes": [[0.66, 0.6], [0.7, 0.65]],
                                       "quantities": ["vertical_strain", "eq1_zz", "eq1_xx"]}}})
    fit = p.box_fit
    assert list(fit.members) == ["0.7x0.6", "0.66x0.6", "0.7x0.65"]
    assert list(fit.members["0.66x0.6"]) == ["paper_mu0.3"]
    assert list(fit.members["0.66x0.6"]["paper_mu0.3"]) == [1, 2]
    assert p.params("study-box-fit")["quantities"] == ["vertical_strain", "eq1_zz", "eq1_xx"]
    assert len(p.inputs("study-box-fit")["compaction"]) == (
        DEFAULT["scenes"]["paper_mu0.3"]["seeds"] + 2 * 2)
    off = check({"studies": {"box_fit": {"enabled": False}}})
    assert off.box_fit is None and not off.enabled("study-box-fit")
    assert not [k for k in off.scenes if k.startswith("studies/box_fit/")]


@pytest.mark.parametrize("change, key", [
    ({"boxes": [[0.7, 0.6], [0.6, 0.7]]}, "studies.box_fit.boxes[0]' = [0.7, 0.6]"),
    ({"boxes": [[0.6, 0.7], [0.6, 0.7]]}, "studies.box_fit.boxes[1]' = [0.6, 0.7]"),
    ({"boxes": [[0.6, 0.7], [0.648, 0.648]]}, "studies.box_fit.boxes' ="),   # one area
    ({"boxes": [[0.35, 0.3], [1.4, 1.2]]}, "studies.box_fit.boxes' ="),       # one aspect
    ({"boxes": [[0.6, 0.7], [0.02, 0.02]]}, "studies.box_fit.boxes[1]"),     # too small
    ({"boxes": [[0.6, 0.7], [0.0, 0.6]]}, "['box_fit']['boxes'][1][0]"),   # the schema
    ({"boxes": [[0.6, 0.7]]}, "['box_fit']['boxes']"),
    ({"boxes": [[0.6, 0.7, 1.0], [0.64, 0.64]]}, "['box_fit']['boxes'][0]"),
    ({"seeds": 1}, "['box_fit']['seeds']"),
    ({"scenes": ["nope"]}, "studies.box_fit.scenes"),
    ({"quantities": ["eq2_zz"]}, "['box_fit']['quantities'][0]"),
    ({"quantities": ["vertical_strain"]}, "studies.box_fit.quantities' = ['vertical_strain']"),
])
def test_a_wrong_box_fit_setting_names_its_key(change, key):
    from snakemake.exceptions import WorkflowError
    with pytest.raises((WorkflowError, ConfigError)) as info:
        check({"studies": {"box_fit": change}})
    assert key in str(info.value)


def test_a_scene_without_the_papers_case_or_of_another_box_is_refused():
    cfg = copy.deepcopy(DEFAULT)
    cfg["scenes"]["plain"] = {"scene": {}, "outputs": [], "seeds": 2}
    cfg["studies"]["box_fit"] = {"scenes": ["paper_mu0", "plain"]}
    validate(cfg, SCHEMA)
    with pytest.raises(ConfigError, match="studies.box_fit.scenes.*'plain'.*reference"):
        plan(cfg)
    cfg["scenes"]["plain"] = {"scene": {"box": {"upper": [0.6, 0.6, None]}}, "outputs": [],
                              "seeds": 2, "reference": "mu0"}
    validate(cfg, SCHEMA)
    with pytest.raises(ConfigError, match="studies.box_fit.scenes.*'plain'.*share today's box"):
        plan(cfg)
