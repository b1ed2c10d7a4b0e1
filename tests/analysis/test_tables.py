"""The paper's comparison table: reference values, the whole-box identity, rendering."""

import math

import numpy as np
import pytest
import yaml

from granular.analysis import tables
from granular.io import datasets
from granular.model.scene import Scene
from granular.pipeline import analysis as stages_analysis
from granular.pipeline import simulation

from pathlib import Path

VALUES = Path(__file__).resolve().parents[2] / "workflow" / "data" / "paper_values.yaml"


def test_reference_dataset_holds_the_transcribed_values():
    """paper_reference carries the YAML's tensors and numbers unchanged."""
    values = yaml.safe_load(VALUES.read_text())
    ref = datasets.paper_reference_dataset(values)
    for case, v in values["cases"].items():
        np.testing.assert_array_equal(ref["stress_eq1"].sel(case=case), v["stress_eq1"])
        assert float(ref["vertical_strain"].sel(case=case)) == v["vertical_strain"]
    assert float(ref["stress_eq1"].sel(case="mu0", i="x", j="x")) == -1663.1


@pytest.fixture(scope="module")
def compacted(tmp_path_factory):
    d = tmp_path_factory.mktemp("tbl")
    sc = Scene.from_mapping({
        "particles": {"count": 24, "total_mass": None}, "box": {"upper": [0.3, 0.2, None]},
        "settle": {"kinetic_energy_threshold": 1e-6, "window": 0.2, "max_time": 10.0,
                   "snapshot_times": []},
        "compact": {"duration": 0.05, "velocity": -0.001},
        # 24 frictionless spheres: a rattler sliding on the floor loses energy only in
        # collisions, so when the packing comes to rest depends on the trajectory (on dt);
        # with this step it is at rest within 4 s
        "integrator": {"dt_fraction": 0.02}})
    simulation.run_settle(sc, d / "settled.nc")
    simulation.run_compact(sc, d / "settled.nc", d / "compaction.nc")
    stages_analysis.run_paper_reference(VALUES, d / "ref.nc")
    return d


def test_table_explains_eq1_minus_eq2_by_the_centre_of_mass(compacted):
    """For a frictionless packing at rest between floor and top wall, Eq. 1's sigma_33 equals
    -(T + W z_bar/H)/A and Eq. 1 - Eq. 2 equals W (1/2 - z_bar/H)/A."""
    ref = datasets.open_dataset(compacted / "ref.nc")
    ds = datasets.open_dataset(compacted / "compaction.nc")
    t = tables.stress_table({"tiny": (ds, "mu0")}, ref, at=0.05).iloc[0]
    scale = abs(t["eq1_zz_Pa"])
    assert t["final_time_s"] == pytest.approx(0.05, rel=1e-3)   # a whole number of steps
    assert t["eq1_zz_Pa"] == pytest.approx(t["identity_eq1_zz_Pa"], abs=5e-3 * scale)
    assert t["eq1_minus_eq2_zz_final_Pa"] == pytest.approx(t["com_offset_Pa"], abs=5e-3 * scale)
    assert t["paper_eq1_yy_Pa"] == -1550.2
    assert t["vertical_strain"] == pytest.approx(float(ds["vertical_strain"][-1]))


def test_markdown_and_csv_files(compacted, tmp_path):
    """run_stress_table writes a csv with one row per scene and a Markdown table naming them."""
    stages_analysis.run_stress_table({"a": (compacted / "compaction.nc", "mu0"),
                             "b": (compacted / "compaction.nc", None)},
                            compacted / "ref.nc", tmp_path / "t.csv", tmp_path / "t.md")
    import pandas as pd
    df = pd.read_csv(tmp_path / "t.csv")
    assert list(df["scene"]) == ["a", "b"]
    assert math.isnan(df["paper_eq1_xx_Pa"][1])
    md = (tmp_path / "t.md").read_text()
    assert "| a |" in md and "| b |" in md and "-1663.1" in md
