"""The structure study (granular.studies.structure) on packings and stresses whose answer is
known: two well separated groups of stresses split where they are, a structural number that
follows the groups separates them and one that does not, does not; the dataset, the
Markdown and the figure are made from one another; a packing's structure.nc carries the
table's units."""

import itertools

import numpy as np
import pytest

from granular.analysis import structure
from granular.io import datasets
from granular.plots.studies import structure as figure
from granular.studies.structure import report, summary


def test_separation_and_correlation():
    mode = np.array([0, 0, 0, 1, 1, 1], float)
    follows = np.array([1.0, 1.1, 0.9, 2.0, 2.1, 1.9])
    a, b, d = summary.separation(follows, mode)
    assert (a, b) == pytest.approx((1.0, 2.0)) and d == pytest.approx(10.0)
    assert summary.disjoint(follows, mode)
    assert not summary.disjoint(np.array([1.0, 2.0, 1.5, 1.2, 1.9, 1.4]), mode)
    assert summary.correlation(follows, 2 * follows + 1) == pytest.approx(1.0)


def _box(n, squeeze, jitter, rng):
    """A simple cubic packing of n^3 spheres (radius 0.5) in a walled box, centres jittered."""
    a = 1.0 - squeeze
    cells = np.array(list(itertools.product(range(n), repeat=3)), float)
    position = cells * a + 0.5 + rng.uniform(-jitter, jitter, size=cells.shape)
    side = (n - 1) * a + 1.0
    walls = {"x_min": 0.0, "x_max": side, "y_min": 0.0, "y_max": side, "z_min": 0.0}
    return position, np.full(len(position), 0.5), walls, side


def test_study_dataset_report_and_figure(tmp_path):
    rng = np.random.default_rng(7)
    members = {}
    for scene in ("paper_mu0", "paper_mu0.3"):
        for seed in range(1, 7):
            more = seed > 3
            pos, r, walls, side = _box(5, 0.02, 0.02, rng)
            m = structure.measure(pos, r, walls, np.zeros(3), [side, side, np.nan],
                                  bin_width=0.05, depth=3.0)
            q = {"eq1_xx": -1630.0 - seed if more else -1550.0 + seed,
                 "eq1_yy": -1600.0, "eq1_zz": -1600.0 + seed,
                 "solid_fraction": 0.6 + 0.01 * more,
                 "lateral_pressure": np.arange(6.0) + 100 * more}
            members[(scene, seed)] = (m, q)
    ds = summary.study_dataset(members, ["paper_mu0", "paper_mu0.3"])
    datasets.write(ds, tmp_path / "s.nc", "study-structure", {})
    ds = datasets.open_dataset(tmp_path / "s.nc", "study-structure")
    assert ds["eq1_xx"].attrs["units"] == "Pa"
    np.testing.assert_array_equal(ds["mode"].sel(scene="paper_mu0").values,
                                  [0, 0, 0, 1, 1, 1])
    md = report.markdown(ds)
    assert "| solid fraction | 0.600 | 0.610 |" in md and "seeds 4, 5, 6 the more" in md
    assert "| wall pressure, z 0.2-0.4 m (Pa) | 1.0 | 101.0 |" in md
    figure(ds, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 0


def test_structure_file_of_one_packing(tmp_path):
    rng = np.random.default_rng(8)
    pos, r, walls, side = _box(4, 0.02, 0.0, rng)
    m = structure.measure(pos, r, walls, np.zeros(3), [side, side, np.nan])
    datasets.write(datasets.structure_dataset(m), tmp_path / "structure.nc", "structure",
                   m["settings"])
    ds = datasets.open_dataset(tmp_path / "structure.nc", "structure")
    assert ds["q6"].dims == ("particle",) and ds["q6"].attrs["units"] == "1"
    assert ds["density_profile"].dims == ("lateral_wall", "wall_distance")
    assert list(ds["lateral_wall"].values) == list(structure.LATERAL)
    assert ds.attrs["structure_rule"] == "cutoff"
    assert float(ds["z_walls"]) == pytest.approx(m["z_walls"])
