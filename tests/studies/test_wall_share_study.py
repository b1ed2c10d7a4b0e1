"""The wall-share study (granular.studies.wall_share) on values whose answer is known: a
variant that adds a constant to the share moves it by that constant over the reference law's
spread, the paper's share is reached by the variant whose members straddle it and by no
other, and the plan runs each variant on the first seeds of the frictional scenes only."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from snakemake.utils import validate

from granular.analysis.quantities import QUANTITIES
from granular.io import datasets
from granular.model.mapping import deep_merge
from granular.pipeline.plan import ConfigError, plan
from granular.plots.studies import wall_share as figure
from granular.studies.wall_share import report, summary

ROOT = Path(__file__).resolve().parents[2]
PAPER = yaml.safe_load((ROOT / "workflow" / "data" / "paper_values.yaml").read_text())


def _values(rng):
    """Four members of this project's law with shares near 5 %, a variant 'high' with each
    member's share + 5 points (about the paper's 10 %) and a variant 'same'."""
    values = {}
    for s in (1, 2, 3, 4):
        got = {q.name: rng.normal(-1500.0, 20.0) for q in QUANTITIES}
        got["lateral_weight_fraction"] = 0.05 + 0.01 * (s - 2.5)
        values[("granular", "paper_mu0.3", s)] = got
        values[("high", "paper_mu0.3", s)] = dict(
            got, lateral_weight_fraction=got["lateral_weight_fraction"] + 0.05)
        values[("same", "paper_mu0.3", s)] = dict(got)
    return values


def test_a_constant_shift_of_the_share_and_the_variant_that_reaches_the_paper(tmp_path):
    ref = datasets.paper_reference_dataset(PAPER)
    laws = {"granular": "cap: total", "high": "cap: elastic", "same": "history: project"}
    ds = summary.wall_share_dataset(_values(np.random.default_rng(5)),
                                    ["granular", "high", "same"], ["paper_mu0.3"], laws, ref,
                                    {"paper_mu0.3": "mu0.3"})
    datasets.write(ds, tmp_path / "w.nc", "study-wall-share", {})
    ds = datasets.open_dataset(tmp_path / "w.nc", "study-wall-share")
    spread = np.std([0.05 + 0.01 * (s - 2.5) for s in (1, 2, 3, 4)], ddof=1)
    d = ds["difference"].sel(tangential="high", quantity="lateral_weight_fraction")
    np.testing.assert_allclose(d, 0.05 / spread, rtol=1e-12)
    np.testing.assert_allclose(ds["difference"].sel(tangential="same"), 0.0, atol=1e-12)
    assert float(ds["paper_lateral_weight_fraction"].sel(scene="paper_mu0.3")) == \
        pytest.approx(0.10)
    assert float(ds["paper_eq1_xx"].sel(scene="paper_mu0.3")) == pytest.approx(-1299.80)
    assert ds["paper_eq1_xx"].attrs["units"] == "Pa"
    md = report.markdown(ds)
    reached = md.split("is reached by: ")[1].split(". ")[0]
    assert "high (inside its members' range)" in reached
    assert "granular" not in reached and "same" not in reached
    assert "- high: cap: elastic" in md
    figure(ds, tmp_path / "w.png")
    assert (tmp_path / "w.png").stat().st_size > 10_000


def _config(**wall_share):
    """The default config with the smoke run's overlay (as Snakemake merges them), its
    wall-share study set to ``wall_share``, validated and defaulted by the schema."""
    config = deep_merge(yaml.safe_load((ROOT / "config" / "config.yaml").read_text()),
                    yaml.safe_load((ROOT / "config" / "smoke.yaml").read_text()))
    config["studies"]["wall_share"] = {"seeds": 2, "variants": {"liggghts": "liggghts"},
                                       **wall_share}
    validate(config, str(ROOT / "workflow" / "schemas" / "config.schema.yaml"))
    return config


def test_the_plan_runs_each_variant_on_the_first_seeds_of_the_frictional_scenes():
    p = plan(_config())
    study = p.wall_share
    assert study.scenes == ["smoke_mu0.3"]
    own = study.members["granular"]["smoke_mu0.3"]
    assert own == dict(list(p.members["smoke_mu0.3"].items())[:2])
    keys = study.members["liggghts"]["smoke_mu0.3"]
    assert list(keys) == list(own)
    for seed, key in keys.items():
        varied, base = p.scenes[key], p.scenes[own[seed]]
        assert varied.contact.tangential.history == "project"
        assert varied.particles.seed == base.particles.seed
        assert varied.contact.friction == base.contact.friction


@pytest.mark.parametrize("bad, key", [({"variants": {"granular": "lammps"}}, "granular"),
                                      ({"seeds": 9}, "seeds"),
                                      ({"variants": {"x": "nonsense"}}, "tangential")])
def test_the_plan_refuses_a_wall_share_study_it_cannot_run(bad, key):
    with pytest.raises(ConfigError, match=key):
        plan(_config(**bad))
