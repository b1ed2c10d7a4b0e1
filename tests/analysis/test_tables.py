"""The paper's comparison table: reference values, the whole-box identity, rendering."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from granular.analysis import tables
from granular.io import datasets
from granular.model.scene import Scene
from granular.pipeline import postprocess, simulation

VALUES = Path(__file__).resolve().parents[2] / "workflow" / "data" / "paper_values.yaml"


def test_reference_dataset_holds_the_transcribed_values():
    """paper_reference carries the YAML's tensors and numbers unchanged."""
    values = yaml.safe_load(VALUES.read_text())
    ref = datasets.paper_reference_dataset(values)
    for case, v in values["cases"].items():
        np.testing.assert_array_equal(ref["stress_eq1"].sel(case=case), v["stress_eq1"])
        assert float(ref["vertical_strain"].sel(case=case)) == v["vertical_strain"]
    assert float(ref["stress_eq1"].sel(case="mu0", i="x", j="x")) == -1663.1


def _tiny(seed):
    return Scene.from_mapping({
        "particles": {"count": 24, "total_mass": None, "seed": seed},
        "box": {"upper": [0.3, 0.2, None]},
        "settle": {"kinetic_energy_threshold": 1e-6, "window": 0.2, "max_time": 10.0,
                   "snapshot_times": []},
        "compact": {"duration": 0.05, "velocity": -0.001},
        # 24 frictionless spheres: a rattler sliding on the floor loses energy only in
        # collisions, so when the packing comes to rest depends on the trajectory (on dt);
        # with this step it is at rest within 4 s
        "integrator": {"dt_fraction": 0.02}})


@pytest.fixture(scope="module")
def compacted(tmp_path_factory):
    """Two members (seeds 1 and 2) of a tiny frictionless scene, and the paper's values."""
    d = tmp_path_factory.mktemp("tbl")
    for seed in (1, 2):
        sc = _tiny(seed)
        simulation.run_settle(sc, d / f"settled{seed}.nc")
        simulation.run_compact(sc, d / f"settled{seed}.nc", d / f"compaction{seed}.nc")
    postprocess.run_paper_reference(VALUES, d / "ref.nc")
    return d


def test_table_explains_eq1_minus_eq2_by_the_centre_of_mass(compacted):
    """For a frictionless packing at rest between floor and top wall, Eq. 1's sigma_33 equals
    -(T + W z_bar/H)/A and Eq. 1 - Eq. 2 equals W (1/2 - z_bar/H)/A."""
    ds = datasets.open_dataset(compacted / "compaction1.nc")
    t = tables.quantities(ds, at=0.05)
    scale = abs(t["eq1_zz"])
    assert t["final_time"] == pytest.approx(0.05, rel=1e-3)   # a whole number of steps
    assert t["eq1_zz"] == pytest.approx(t["identity_eq1_zz"], abs=5e-3 * scale)
    assert t["gap_zz"] == pytest.approx(t["com_prediction"], abs=5e-3 * scale)
    assert t["vertical_strain"] == pytest.approx(float(ds["vertical_strain"][-1]))
    assert set(tables.QUANTITY) <= set(t)


def test_summary_of_an_ensemble_against_a_value():
    """Mean, sample standard deviation, range, z-score and inside-range of known numbers."""
    s = tables.summary([1.0, 2.0, 3.0, 4.0, np.nan], paper=5.0)
    assert (s["n"], s["mean"], s["min"], s["max"]) == (4, 2.5, 1.0, 4.0)
    assert s["std"] == pytest.approx(math.sqrt(5.0 / 3.0))
    assert s["z"] == pytest.approx(2.5 / math.sqrt(5.0 / 3.0))
    assert s["inside"] is False
    assert tables.summary([1.0, 2.0, 3.0], paper=1.0)["inside"] is True
    none = tables.summary([1.0, 2.0])
    assert none["inside"] is None and math.isnan(none["z"])
    assert math.isnan(tables.summary([3.0], paper=1.0)["std"])      # one member: no spread


def test_the_paper_value_of_each_quantity():
    """Tensor components by (i, j), the reported numbers by name, NaN where none is given."""
    ref = datasets.paper_reference_dataset(yaml.safe_load(VALUES.read_text()))
    assert tables.paper_value(ref, "mu0.3", "eq1_yz") == -21.43
    assert tables.paper_value(ref, "mu0.3", "eq1_zy") == -22.51
    assert tables.paper_value(ref, "mu0.3", "lateral_weight_fraction") == 0.10
    assert math.isnan(tables.paper_value(ref, "mu0", "lateral_weight_fraction"))
    assert math.isnan(tables.paper_value(ref, "mu0", "eq2_zz"))
    assert math.isnan(tables.paper_value(ref, None, "eq1_xx"))


def test_ensemble_files_hold_every_member_and_the_statistics(compacted, tmp_path):
    """run_stress_table: the dataset holds each member's quantities and the paper's values;
    the csv's statistics are those of the members; the Markdown and figure are written."""
    import pandas as pd
    files = {1: compacted / "compaction1.nc", 2: compacted / "compaction2.nc"}
    out = {k: tmp_path / f"t.{k}" for k in ("nc", "csv", "md", "png")}
    postprocess.run_stress_table({"a": ("mu0", files), "b": (None, {1: files[1]})},
                                     compacted / "ref.nc", out["nc"], out["csv"], out["md"],
                                     out["png"], at=0.05)
    ens = datasets.open_dataset(out["nc"], "stress-table")
    q = {s: tables.quantities(datasets.open_dataset(f), at=0.05) for s, f in files.items()}
    assert list(ens["seed"].values) == [1, 2]
    assert float(ens["eq1_zz"].sel(scene="a", seed=2)) == q[2]["eq1_zz"]
    assert math.isnan(float(ens["eq1_zz"].sel(scene="b", seed=2)))
    assert float(ens["paper_eq1_yy"].sel(scene="a")) == -1550.2
    assert ens["eq1_zz"].attrs["units"] == "Pa"
    assert len(ens.attrs["parents"].split()) == 4           # the reference and 3 members
    df = pd.read_csv(out["csv"])
    assert len(df) == 2 * len(tables.QUANTITIES)
    row = df[(df.scene == "a") & (df.quantity == "eq1_zz")].iloc[0]
    assert row["mean"] == pytest.approx(0.5 * (q[1]["eq1_zz"] + q[2]["eq1_zz"]), rel=1e-5)
    assert row["std"] == pytest.approx(abs(q[1]["eq1_zz"] - q[2]["eq1_zz"]) / math.sqrt(2),
                                       rel=1e-5)
    assert row["paper"] == -1637.0 and row["n"] == 2
    assert df[(df.scene == "b")]["n"].max() == 1
    md = out["md"].read_text()
    assert "## a: 2 seeds, against the paper's mu0" in md and "-1663.1" in md
    from PIL import Image
    with Image.open(out["png"]) as im:
        assert im.text["granular_code_of"] == "stress-table"
        assert ens.attrs["dataset_id"] in im.text["Source"]
