"""The Janssen study on tiny columns: the balance of each settled column, the files, and
the report's reading (granular.studies.janssen)."""

import numpy as np
import pytest

from granular.io import datasets
from granular.model.materials import wall_coefficients
from granular.studies.janssen import stages
from granular.studies.janssen.columns import column


def test_a_column_scene_has_walls_of_their_own_friction_and_a_floor_of_the_particles():
    c = column(0.4, 2, 0.1, particle_friction=0.5)
    sc = c.scene
    assert sc.contact.friction == 0.5
    assert [wall_coefficients(sc, lb).mu for lb in ("x_min", "y_max", "z_min")] == [0.1, 0.1, 0.5]
    assert sc.box.upper[:2] == (0.4, 0.4) and "z_max" not in sc.box.walls


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """Columns of side 0.15 m at 1, 2 and 3 D, walls of mu_w 0.2 and 0.5, and the summary."""
    d = tmp_path_factory.mktemp("janssen")
    files = []
    for mu in (0.2, 0.5):
        files.append(d / f"mu{mu:g}.nc")
        stages.run_columns(files[-1], 0.15, [1, 2, 3], mu, particle_friction=0.5, max_time=6.0)
    out = stages.run_summary(files, d / "janssen.nc", d / "janssen.md", d / "janssen.png")
    return d, out


def test_every_settled_column_balances_its_weight(tiny):
    """Bottom + lateral walls carry the weight (equilibrium, 1 %), the bottom never more
    than the weight, the walls' friction never beyond its Coulomb limit, and mobilised
    further when the bottom is lowered."""
    _, ds = tiny
    w = ds["column_weight"].values
    np.testing.assert_allclose(ds["bottom_force"].values + ds["lateral_force"].values, w,
                               rtol=1e-2)
    assert np.all(ds["bottom_force"].values <= w * (1 + 1e-2))
    assert np.all(ds["mobilised_friction"].values <= 1.0 + 1e-9)
    assert np.all(ds["final_energy"].values <= 5e-7 * ds["n_particles"].values)
    # lowering the bottom makes the grains slide down the walls: friction near its limit
    lowered = ds["mobilised_friction_lowered"].values
    assert lowered.mean() > 0.7 and lowered.mean() > ds["mobilised_friction"].values.mean()
    # a rougher wall holds more of the weight of the tallest column
    tall = ds["nominal_height"].values == 3
    share = 1 - ds["bottom_force"].values[tall] / w[tall]
    mu = ds["wall_friction"].values[tall]
    assert share[np.argmax(mu)] > share[np.argmin(mu)]


def test_the_study_writes_its_fits_report_and_figure(tiny):
    d, ds = tiny
    assert list(ds["fit_wall_friction"].values) == [0.2, 0.5, 0.2, 0.5]
    assert list(ds["fit_state"].values) == ["bottom lowered"] * 2 + ["settled"] * 2
    assert np.all(np.isfinite(ds["k_ratio"].values)) and np.all(ds["k_ratio"].values > 0)
    again = datasets.open_dataset(d / "janssen.nc", "study-janssen")
    assert again.attrs["dataset_id"] == ds.attrs["dataset_id"]
    text = (d / "janssen.md").read_text()
    assert "| 0.2 |" in text and "K ranges over" in text and "% of its mean" in text
    assert (d / "janssen.png").stat().st_size > 10_000
