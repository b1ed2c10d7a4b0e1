"""The code of each stage (granular.pipeline.params): every stage's entry points exist, and
each stage's fingerprint covers the writing of its output."""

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
