"""The stage registry, the rules and their scripts agree (granular.pipeline.registry), and the
plan's jobs derived from it form a closed DAG: every rule is a stage's, runs that stage's script
and calls its entry point; every file a job reads is a file the run makes or a source; no
two jobs write one file; a stage is marked as simulating exactly when its code reaches the
engine."""

import copy
import re
from pathlib import Path

import pytest
import yaml
from snakemake.utils import validate

from granular.io import provenance
from granular.io.provenance import PACKAGE
from granular.pipeline.plan import ConfigError, plan
from granular.pipeline.registry import SIMULATED_STAGES, STAGES, rule_stage
from granular.sources import imports_top, module_paths

ROOT = Path(__file__).resolve().parents[2]
RULES = sorted((ROOT / "workflow" / "rules").glob("*.smk"))
SCHEMA = str(ROOT / "workflow" / "schemas" / "config.schema.yaml")
FIGURES = yaml.safe_load((ROOT / "workflow" / "data" / "figures.yaml").read_text())


def _rules():
    """``{rule name: its text}`` of every rule of workflow/rules/."""
    out = {}
    for path in RULES:
        blocks = re.split(r"^rule (\w+):\n", path.read_text(), flags=re.M)
        out.update(dict(zip(blocks[1::2], blocks[2::2])))
    return out


RULE_TEXT = _rules()


def _config(*extra):
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    for path in extra:
        cfg = _merged(cfg, yaml.safe_load((ROOT / path).read_text()))
    cfg = copy.deepcopy(cfg)
    validate(cfg, SCHEMA)
    return cfg


def _merged(a, b):
    """Snakemake's merge of a second config file: mappings deeply, everything else replaced."""
    out = dict(a)
    for k, v in b.items():
        out[k] = _merged(a[k], v) if isinstance(v, dict) and isinstance(a.get(k), dict) else v
    return out


def test_every_rule_is_a_stage_and_runs_its_script():
    assert set(RULE_TEXT) >= {"generate", "settle", "catalog"}
    for rule, text in RULE_TEXT.items():
        stage = rule_stage(rule)
        script = re.search(r'script:\s*\n\s*"\.\./scripts/([\w.]+)"', text)
        assert script and script.group(1) == stage.script, rule
        source = (ROOT / "workflow" / "scripts" / stage.script).read_text()
        for entry in stage.entry:
            assert entry.rpartition(":")[2] in source, (rule, entry)


def test_every_rule_takes_its_outputs_log_and_params_from_its_own_entry():
    for rule, text in RULE_TEXT.items():
        key = rule_stage(rule).key
        for helper in ("outputs", "log_of", "params"):
            assert re.findall(rf'{helper}\("([^"]+)"\)', text) == [key], (rule, helper)
        bench = re.findall(r'benchmark_of\("([^"]+)"\)', text)
        assert bench == ([key] if STAGES[key].benchmark else []), rule
        for helper in ("inputs", "threads_of", "resources_of"):
            assert set(re.findall(rf'{helper}\("([^"]+)"\)', text)) <= {key}, (rule, helper)
        if "resources_of" in text:
            assert STAGES[key].resources is not None, rule


def test_every_stage_of_the_workflow_has_a_rule():
    ruled = {rule_stage(r).key for r in RULE_TEXT}
    assert ruled == {k for k, s in STAGES.items() if s.scope != "cli"}


def test_local_rules_are_the_stages_marked_local():
    text = (ROOT / "Snakefile").read_text()
    block = re.search(r"^localrules:\n((?:\s+\w+,\n)+)", text, flags=re.M).group(1)
    local = set(re.findall(r"(\w+),", block)) - {"all"}
    assert local == {s.rule for s in STAGES.values() if s.local}


@pytest.mark.parametrize("key", sorted(STAGES))
def test_a_stage_simulates_exactly_when_its_code_reaches_the_kernels(key):
    """``simulates`` decides which jobs import numba: it must be what the code does (the
    engine's numba-free parts, its result types and walls, do not count)."""
    reached = {module for module, _ in provenance.units(*STAGES[key].entry)}
    paths = module_paths(PACKAGE)
    kernels = sorted(m for m in reached if imports_top(paths[m], "numba"))
    assert bool(kernels) == (key in SIMULATED_STAGES), kernels


def test_a_script_starts_without_numba_and_without_matplotlib_unless_it_draws():
    """Each rule script's imports, in a fresh process each: numba (and the engine's kernels)
    come only when a job runs the engine, matplotlib only for a stage that writes a figure
    (a job's start-up is most of a short job's time)."""
    import subprocess
    import sys
    probe = ("import sys\n{imports}\nprint(' '.join(m for m in ('numba', 'matplotlib', "
             "'granular.engine.engine') if m in sys.modules))")
    imports_of, procs = {}, {}
    for key, stage in STAGES.items():
        if stage.scope == "cli":                 # no rule, no script
            continue
        text = (ROOT / "workflow" / "scripts" / stage.script).read_text()
        imports_of[key] = "\n".join(sorted(line for line in text.splitlines()
                                           if line.startswith(("import ", "from "))))
    for imports in set(imports_of.values()):     # one process for scripts importing alike
        procs[imports] = subprocess.Popen([sys.executable, "-c", probe.format(imports=imports)],
                                          stdout=subprocess.PIPE, text=True, cwd=ROOT)
    loaded_by = {}
    for imports, proc in procs.items():
        loaded_by[imports] = set(proc.communicate(timeout=300)[0].split())
        assert proc.returncode == 0, imports
    for key, imports in imports_of.items():
        loaded = loaded_by[imports]
        draws = any(t.endswith(".png") for t in STAGES[key].outputs.values())
        assert "numba" not in loaded and "granular.engine.engine" not in loaded, key
        assert ("matplotlib" in loaded) <= draws, key


def test_every_template_uses_only_its_scope_wildcards():
    allowed = {"scene": {"scene"}, "figure": {"scene", "figure"}, "sweep": {"sweep"},
               "column": {"wall_friction"}, "run": set(), "cli": set()}
    for key, s in STAGES.items():
        for template in [*s.outputs.values(), s.log, s.benchmark or ""]:
            assert set(re.findall(r"{(\w+)}", template)) <= allowed[s.scope], (key, template)


@pytest.mark.parametrize("extra", [(), ("config/smoke.yaml",)], ids=["default", "smoke"])
def test_the_plans_jobs_form_a_closed_dag(extra):
    """Each output is written by one job; each input a job reads is an output of another
    job (or the paper's values, a source); every dataset is in the catalog."""
    p = plan(_config(*extra), FIGURES)
    jobs = p.jobs()
    made = {}
    for stage, wc in jobs:
        for path in p.outputs_of(stage, **wc):
            assert path not in made, (path, stage, made.get(path))
            made[path] = stage
    for stage, wc in jobs:
        for name, paths in p.inputs(stage, **wc).items():
            for path in [paths] if isinstance(paths, str) else paths:
                assert path in made, (stage, wc, name, path)
    catalogued = set(p.inputs("catalog")["datasets"])
    assert catalogued == {f for f, stage in made.items() if f.endswith(".nc")}
    assert set(p.targets()) == set(made)


def test_the_default_plan_has_the_paper_scenes_ensembles_and_every_study():
    p = plan(_config(), FIGURES)
    stages = [stage for stage, _ in p.jobs()]
    assert stages.count("figure") == len(FIGURES) * len(p.config["run"])
    assert stages.count("compact") >= sum(len(m) for m in p.members.values())
    assert {k for k, s in STAGES.items() if k.startswith("study-")} <= set(stages)
    # the params a rule gets are the names the plan declares, for every job
    for stage, wc in p.jobs()[:: max(1, len(stages) // 40)]:
        assert list(p.params(stage, **wc)) == p.param_names(stage), stage


def test_studies_off_plans_no_study_job():
    cfg = _config()
    cfg["studies"]["enabled"] = False
    stages = {stage for stage, _ in plan(cfg, FIGURES).jobs()}
    assert not any(s.startswith("study-") for s in stages)
    assert {"generate", "stress-table", "catalog"} <= stages


LIGGGHTS = ROOT / "tests" / "data" / "liggghts"


def _imported(**entry):
    cfg = _config()
    cfg["scenes"]["theirs"] = {"scene": {"box": {"upper": [0.3, 0.3, None]}},
                               "outputs": ["settled", "spheres", "field"], "reference": None,
                               "seeds": 1, "import": {"kind": "liggghts",
                                                      "atoms": str(LIGGGHTS / "atoms.dump"),
                                                      "pairs": str(LIGGGHTS / "pairs.dump"),
                                                      "dt": 5e-5}, **entry}
    cfg["run"] = ["theirs"]
    cfg["run_sweeps"], cfg["studies"]["enabled"] = [], False
    return cfg


def test_a_scene_that_imports_its_dumps_is_analysed_without_simulating():
    """Its settled state comes from the import stage, which reads the dumps (a source);
    spheres and field read it as they read a settled state; nothing generates or settles."""
    p = plan(_imported(), FIGURES)
    jobs = {stage: wc for stage, wc in p.jobs()}
    assert {"import-state", "spheres", "field"} <= set(jobs)
    assert not {"generate", "settle", "compact"} & set(jobs)
    assert p.inputs("import-state", scene="theirs") == {
        "atoms": [str(LIGGGHTS / "atoms.dump")], "pairs": [str(LIGGGHTS / "pairs.dump")]}
    assert p.inputs("spheres", scene="theirs")["state"] == p.path("import-state", scene="theirs")
    assert p.params("import-state", scene="theirs")["kind"] == "liggghts"
    assert p.import_pattern() == "theirs"


@pytest.mark.parametrize("entry, key, words", [
    ({"outputs": ["compaction"]}, "scenes.theirs.outputs", "import.series"),
    ({"outputs": ["figures"]}, "scenes.theirs.outputs", "figures (fig4-7_reactions)"),
    ({"outputs": ["initial"]}, "scenes.theirs.outputs", "no initial state"),
    ({"seeds": 3}, "scenes.theirs.seeds", "seeds: 1"),
    ({"import": {"kind": "lammps", "atoms": "/nonexistent/a.dump", "pairs": "p.dump"}},
     "scenes.theirs.import", "matches no file"),
])
def test_an_import_that_cannot_make_what_its_scene_asks_is_refused(entry, key, words):
    with pytest.raises(ConfigError, match=re.escape(key) + ".*" + re.escape(words)):
        plan(_imported(**entry), FIGURES)
