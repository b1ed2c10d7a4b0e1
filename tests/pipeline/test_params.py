"""What each stage depends on (granular.pipeline.params): every stage's entry points exist,
each stage's fingerprint covers the writing of its output, and the engine section counts only
where it is LAMMPS."""

import re
from pathlib import Path

import pytest
import yaml

from granular.io import provenance
from granular.pipeline.params import figure_code, stage_code
from granular.pipeline.registry import STAGE_CODE

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("key", sorted(set(STAGE_CODE) - {"figure"}))   # figures: below
def test_every_stage_resolves_and_reaches_the_writing_of_its_output(key):
    """Every output is written through ``atomic_path``: a stage whose closure misses it has
    entry points that are not what its rule runs."""
    code = stage_code(key)
    assert re.fullmatch(r"[0-9a-f]{16}", code.fingerprint)
    reached = provenance.units(*STAGE_CODE[key])
    assert ("granular.io.datasets", "atomic_path") in reached, key


def test_every_figure_of_the_table_has_its_own_code():
    table = yaml.safe_load((ROOT / "workflow" / "data" / "figures.yaml").read_text())
    codes = {name: figure_code(spec["function"]) for name, spec in table.items()}
    assert len({c.fingerprint for c in codes.values()}) == len(codes)
    for name, c in codes.items():
        assert (("granular.plots.paper", table[name]["function"])
                in provenance.units("granular.plots.paper:" + table[name]["function"]))
        assert c.key == f"figure:{table[name]['function']}"


def test_an_unknown_stage_is_a_key_error():
    with pytest.raises(KeyError):
        stage_code("setle")


def test_the_engine_counts_only_when_it_is_lammps_and_then_with_its_version():
    """A scene on this project's engine keeps the parameters (and so the ids) it had before
    the engine section existed; a lammps scene's parameters name the engine and LAMMPS'
    version, and a rule rebuilds the same scene from them."""
    from granular.lammps import version
    from granular.model.scene import Scene
    from granular.pipeline.params import parameters, scene_from_params
    ours = Scene.from_mapping({"name": "a"})
    assert "engine" not in parameters(ours, "settle")
    sc = Scene.from_mapping({"name": "a", "integrator": {"scheme": "verlet"},
                             "engine": {"name": "lammps", "ranks": 2}})
    p = parameters(sc, "settle")
    assert p["engine"]["lammps_version"] == version() and p["engine"]["ranks"] == 2
    assert scene_from_params(p, "a") == sc
    assert parameters(sc.updated({"engine": {"ranks": 1}}), "settle") != p
