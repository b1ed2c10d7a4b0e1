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
from granular.pipeline.registry import STAGES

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
    assert len(p.sweep_cases["default"]) == 4 * 3 * 3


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


# ------------------------------------------------------------------ ensembles and variants


def _without(mapping, *paths):
    m = copy.deepcopy(mapping)
    for path in paths:
        node = m
        for k in path[:-1]:
            node = node[k]
        node.pop(path[-1])
    return m


def test_the_scene_wildcard_takes_every_scene_and_no_other_top_folder():
    """Every scene key of the default run matches the `{scene}` constraint whole, a folder
    outside the scenes' top folders does not, and a scene the plan lacks is refused by name
    when a rule asks for its inputs."""
    import re
    p = check(DEFAULT)
    pattern = re.compile(p.scene_pattern())
    assert all(pattern.fullmatch(key) for key in p.scenes)
    for other in ("tables", "studies_x/a", "catalog", "paper_mu0x", ""):
        assert not pattern.fullmatch(other), other
    with pytest.raises(ConfigError, match="no scene 'sweeps/default/nothing'"):
        p.inputs("compact", scene="sweeps/default/nothing")
    with pytest.raises(ConfigError, match="no scene 'sweeps/default/nothing'"):
        p.params("settle", scene="sweeps/default/nothing")


def test_an_ensemble_is_its_scene_and_the_next_seeds():
    """A scene of `seeds: n` has members of seeds 1..n: the first is the scene itself (its
    folder), the others differ from it in the generator seed (and name) only."""
    p = check(DEFAULT)
    members = p.members["paper_mu0.3"]
    assert list(members) == list(range(1, DEFAULT["scenes"]["paper_mu0.3"]["seeds"] + 1))
    assert members[1] == "paper_mu0.3"
    assert members[5] == "ensembles/paper_mu0.3/s5"
    own = p.scenes["paper_mu0.3"].to_mapping()
    for seed, key in members.items():
        m = p.scenes[key].to_mapping()
        assert m["particles"]["seed"] == seed
        assert (_without(m, ("name",), ("particles", "seed"))
                == _without(own, ("name",), ("particles", "seed")))
    assert p.table == ["paper_mu0", "paper_mu0.3"]


def test_a_sweep_case_equal_to_a_member_is_made_in_the_ensemble():
    """The sweep's μ = 0.3, N = 1980 cases of seeds 1-3 are members 1-3 of paper_mu0.3: their
    files are made there; other cases make their own."""
    p = check(DEFAULT)
    for seed, owner in ((1, "paper_mu0.3"), (2, "ensembles/paper_mu0.3/s2"),
                        (3, "ensembles/paper_mu0.3/s3")):
        for file in ("initial", "settled", "compaction"):
            assert p.owner(f"sweeps/default/mu0.3_N1980_s{seed}", file) == owner
    assert p.owner("sweeps/default/mu0.3_N4000_s2", "settled") == "sweeps/default/mu0.3_N4000_s2"
    assert p.owner("sweeps/default/mu0.1_N1980_s2", "settled") == "sweeps/default/mu0.1_N1980_s2"


def test_a_settle_reads_no_file_and_initial_nc_is_made_where_it_is_listed():
    """A settle job generates its particles, so it reads no initial state (at most the
    settled state it continues); the generate jobs are those of the scenes that list
    `initial` in their outputs."""
    cfg = copy.deepcopy(DEFAULT)
    cfg["scenes"]["paper_mu0"]["outputs"] = ["figures"]
    p = check(cfg)
    jobs = p.jobs()
    for stage, wc in jobs:
        if stage == "settle":
            inputs = p.inputs("settle", **wc)
            assert set(inputs) <= {"continues"}
            assert all(path.endswith("/settled.nc") for path in inputs.values())
    generated = [wc["scene"] for stage, wc in jobs if stage == "generate"]
    assert generated == ["paper_mu0.3"]
    assert sum(stage == "settle" for stage, _ in jobs) > 100


def test_a_settle_continues_the_latest_settling_of_its_scene_that_stops_before_it():
    """The sensitivity study's thresholds on the translational energy, 1e-3, 1e-4, 1e-5 J,
    follow one trajectory per member, and so does the member's own settling (1e-3 J of the
    total energy, which bounds the translational): each continues the latest one its rule
    stops after, whose job keeps its end. A box variant, a sweep case of another count and a
    LAMMPS member share no trajectory."""
    p = check(DEFAULT)
    member = p.sensitivity.members
    for scene in p.table:
        for seed in range(1, p.sensitivity.seeds + 1):
            keys = {v: member[f"settle_{v}_translational"][scene][seed]
                    for v in ("1e-3J", "1e-4J", "1e-5J")}
            assert p.continued(keys["1e-3J"]) is None and p.kept(keys["1e-3J"])
            assert p.continued(keys["1e-4J"]) == keys["1e-3J"] and p.kept(keys["1e-4J"])
            assert p.continued(keys["1e-5J"]) == keys["1e-4J"] and not p.kept(keys["1e-5J"])
            own = p.members[scene][seed]
            assert p.continued(own) == keys["1e-3J"] and not p.kept(own)
            assert p.inputs("settle", scene=own) == {
                "continues": p.scene_file(keys["1e-3J"], "settled")}
            assert p.params("settle", scene=keys["1e-3J"])["keep"] is True
        assert p.continued(p.members[scene][p.sensitivity.seeds + 1]) is None
        assert p.continued(member["box_0.6x0.7"][scene][1]) is None
    assert p.continued("sweeps/default/mu0.3_N4000_s1") is None
    assert all(p.continued(k) is None for k in p.scenes if k.startswith("studies/engines/"))
    assert len({wc["scene"] for stage, wc in p.jobs() if stage == "settle"
                and p.continued(wc["scene"])}) == 6 * p.sensitivity.seeds


def test_sensitivity_variants_run_on_the_first_seeds_and_share_what_they_can():
    """Each variant runs on the first `seeds` members of each table scene; a settling
    variant generates its member's packing (the same seed), a box variant its own."""
    p = check(DEFAULT)
    study = p.sensitivity
    assert study.scenes == p.table and study.seeds == 4
    keys = study.members["settle_1e-5J_translational"]["paper_mu0"]
    assert list(keys) == [1, 2, 3, 4]
    settle = p.scenes[keys[2]]
    assert settle.settle.kinetic_energy_threshold == 1e-5
    assert settle.settle.energy == "translational" and settle.particles.seed == 2
    assert p.owner(keys[2], "initial") == "ensembles/paper_mu0/s2"
    assert p.owner(keys[2], "settled") == keys[2]
    box = study.members["box_0.6x0.7"]["paper_mu0.3"][3]
    assert p.scenes[box].box.upper[:2] == (0.6, 0.7)
    assert p.owner(box, "initial") == box


@pytest.mark.parametrize("change, key", [
    ({"scenes": {"paper_mu0": {"seeds": 1}}}, "studies.sensitivity.seeds"),
    ({"studies": {"sensitivity": {"seeds": DEFAULT["scenes"]["paper_mu0"]["seeds"] + 1}}},
     "studies.sensitivity.seeds"),                      # more than the ensembles have
    ({"studies": {"sensitivity": {"variants": [{"name": "a", "scene": {}},
                                               {"name": "a", "scene": {}}]}}},
     "studies.sensitivity.variants[1].name"),
    ({"studies": {"sensitivity": {"variants": [{"name": "baseline", "scene": {}}]}}},
     "studies.sensitivity.variants[0].name"),
    ({"studies": {"sensitivity": {"variants": [
        {"name": "x", "scene": {"settle": {"energy": "rotational"}}}]}}}, "settle.energy"),
    ({"studies": {"sensitivity": {"scenes": ["nope"]}}}, "studies.sensitivity.scenes"),
    ({"studies": {"compaction": {"scenes": ["nope"]}}}, "studies.compaction.scenes"),
])
def test_a_wrong_ensemble_or_sensitivity_setting_names_its_key(change, key):
    """Settings the study cannot run with stop the plan with one error naming the key."""
    from snakemake.utils import update_config
    cfg = copy.deepcopy(DEFAULT)
    update_config(cfg, change)
    with pytest.raises((WorkflowError, ConfigError, SceneError)) as info:
        check(cfg)
    assert key in str(info.value)


def test_no_studies_no_sensitivity_scenes():
    """With the studies off, the plan holds no sensitivity scenes (nor needs 2 seeds)."""
    cfg = copy.deepcopy(DEFAULT)
    cfg["studies"] = {"enabled": False}
    cfg["scenes"]["paper_mu0"]["seeds"] = 1
    p = check(cfg)
    assert p.sensitivity is None
    assert not [k for k in p.scenes if k.startswith("studies/")]
    assert p.members["paper_mu0"] == {1: "paper_mu0"}


def test_the_table_reads_the_studies_the_run_makes():
    """The stress table's inputs: the studies' datasets of its reading, those enabled only
    (each its own switch, all off with studies.enabled); their names are the reading's."""
    from granular.analysis.reading import STUDIES
    from granular.pipeline.registry import READ_STUDIES
    assert set(READ_STUDIES) == set(STUDIES)
    p = check(DEFAULT)
    inputs = p.inputs("stress-table")
    assert {k: inputs[k] for k in READ_STUDIES} == {
        k: f"{p.results}/{STAGES[s].outputs['nc']}" for k, s in READ_STUDIES.items()}
    cfg = copy.deepcopy(DEFAULT)
    cfg.setdefault("studies", {}).setdefault("structure", {})["enabled"] = False
    assert set(check(cfg).inputs("stress-table")) == {"compaction", "reference", "box_fit",
                                                      "wall_share"}
    cfg["studies"]["enabled"] = False
    assert set(check(cfg).inputs("stress-table")) == {"compaction", "reference"}
