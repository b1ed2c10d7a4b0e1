"""The engines study's dataset, report and figure (granular.studies.engines) on values whose
differences are known: a constant offset of the other engine is its size over the reference
engine's spread, with no error, and the report and figure say so."""

import numpy as np

from granular.analysis.quantities import QUANTITIES
from granular.io import datasets
from granular.plots.studies import engines as figure
from granular.studies.engines import report, summary


def _values(rng, offset_sd=3.0):
    values = {}
    for scene in ("paper_mu0", "paper_mu0.3"):
        base = {s: {q.name: rng.normal(1.0, 0.1) for q in QUANTITIES} for s in (1, 2, 3, 4)}
        spread = np.std([base[s]["eq1_xx"] for s in base], ddof=1)
        for s, got in base.items():
            values[("granular", scene, s)] = got
            values[("lammps", scene, s)] = dict(got, eq1_xx=got["eq1_xx"] + offset_sd * spread)
            values[("lammps-2ranks", scene, s)] = dict(got)
    return values


def test_a_constant_offset_is_its_size_in_ensemble_deviations(tmp_path):
    ds = summary.engines_dataset(_values(np.random.default_rng(3)),
                                 ["granular", "lammps", "lammps-2ranks"],
                                 ["paper_mu0", "paper_mu0.3"],
                                 {"granular": "Verlet", "lammps": "LAMMPS, 1 rank"})
    datasets.write(ds, tmp_path / "e.nc", "study-engines", {})
    ds = datasets.open_dataset(tmp_path / "e.nc", "study-engines")
    assert list(ds["engine"].values) == ["granular", "lammps", "lammps-2ranks"]
    d = ds["difference"].sel(engine="lammps", quantity="eq1_xx").values
    np.testing.assert_allclose(d, 3.0, rtol=1e-12)
    np.testing.assert_allclose(ds["difference_se"].sel(engine="lammps", quantity="eq1_xx"),
                               0.0, atol=1e-12)
    np.testing.assert_allclose(ds["difference"].sel(engine="lammps-2ranks"), 0.0, atol=1e-12)
    assert np.isnan(ds["difference"].sel(engine="granular")).all()
    md = report.markdown(ds)
    assert md.count("**+3.0 ± 0.0**") == 2 and "matters" in md
    assert "- lammps: LAMMPS, 1 rank" in md
    figure(ds, tmp_path / "e.png")
    assert (tmp_path / "e.png").stat().st_size > 10_000
