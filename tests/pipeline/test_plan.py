"""The workflow config under random wrong values: one clear error naming the key, never a
traceback from deep inside (snakemake's schema validation and granular's plan, in process)."""

import copy
import math
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from granular.model.memory import ResourceError
from granular.model.scene import SceneError
from granular.pipeline.plan import ConfigError, plan

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = str(ROOT / "workflow" / "schemas" / "config.schema.yaml")
DEFAULT = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def check(cfg):
    cfg = copy.deepcopy(cfg)
    validate(cfg, SCHEMA)
    return plan(cfg)


def leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from leaves(v, path + (k,))
    elif isinstance(node, list) and node:
        for i, v in enumerate(node):
            yield from leaves(v, path + (i,))
    else:
        yield path


LEAVES = [p for p in leaves(DEFAULT) if p]
NAMES = {p[-1] for p in LEAVES if isinstance(p[-1], str)}


def test_default_config_is_valid():
    """The shipped config passes and plans its scenes and sweep cases."""
    p = check(DEFAULT)
    assert set(DEFAULT["run"]) <= set(p.scenes)
    assert len(p.sweep_cases["default"]) == 12


BAD = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, -1.0, -1, 0, 10 ** 12, "", "x", True,
                     None, [], {}, [math.nan], ["a"], {"bad key": 1}]),
    st.text(max_size=4), st.floats(allow_nan=True, allow_infinity=True))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(LEAVES), value=BAD, extra=st.booleans())
def test_random_wrong_value_gives_one_clear_error(path, value, extra):
    """A random leaf replaced by a wrong value (or a misspelled key added beside it) either
    leaves a valid config or fails with one error naming a key, of the expected kinds."""
    cfg = copy.deepcopy(DEFAULT)
    node = cfg
    for part in path[:-1]:
        node = node[part]
    if extra and isinstance(node, dict):
        node[f"{path[-1]}_typo"] = value
        named = f"{path[-1]}_typo"
    else:
        node[path[-1]] = value
        named = None
    try:
        check(cfg)
    except (WorkflowError, ConfigError, SceneError) as err:
        msg = str(err)
        assert msg and "Traceback" not in msg
        if named:
            assert named in msg
        else:
            assert any(str(k) in msg for k in path if isinstance(k, str)) or "config" in msg
    else:
        assert named is None   # an unknown key is always refused


@pytest.mark.parametrize("count", [60_000_000, 10 ** 12])
def test_huge_sweep_counts_refused_at_start(count):
    """Sweep counts beyond the schema's limit are refused before any job, naming the key."""
    cfg = copy.deepcopy(DEFAULT)
    cfg["sweeps"]["default"]["count"] = [1980, count]
    with pytest.raises((WorkflowError, ConfigError)) as info:
        check(cfg)
    assert "count" in str(info.value)


def test_count_larger_than_this_machine_is_planned_and_refused_by_its_job(tmp_path):
    """40 million particles need more memory than this machine has. The plan takes them (the
    machine that plans, a cluster's login node, need not be the one that runs) and sizes the
    job's request from the estimate; the job itself refuses, naming the key, before it
    allocates anything."""
    from granular.model.memory import available_memory
    from granular.pipeline import simulation
    from granular.pipeline.resources import job_resources
    cfg = copy.deepcopy(DEFAULT)
    cfg["sweeps"]["default"]["count"] = [40_000_000]
    p = check(cfg)
    key = next(k for k in p.scenes if "N40000000" in k)
    assert job_resources(p.scenes[key], "generate")["mem_mb"] * 2 ** 20 > available_memory()
    with pytest.raises(ResourceError, match="'particles.count' = 40000000 is too large"):
        simulation.run_generate(p.scenes[key], tmp_path / "initial.nc")
    assert not (tmp_path / "initial.nc").exists()
