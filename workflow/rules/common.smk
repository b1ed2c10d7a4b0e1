# Config validation, the scenes of the run and every target and lookup function: the rule
# files carry no other Python logic.
from pathlib import Path

import yaml
from snakemake.utils import validate

from granular.pipeline.params import figure_code, parameters, stage_code
from granular.pipeline.plan import plan
from granular.pipeline.resources import job_resources

validate(config, "../schemas/config.schema.yaml")

RESULTS = config["results"]
ANALYSIS = config["analysis"]
STUDIES = config["studies"]
STUDY_DIR = f"{RESULTS}/studies"

# every scene is validated before anything runs, so a bad value stops the workflow at once
PLAN = plan(config)
SCENES = PLAN.scenes  # scene key (its folder below RESULTS) -> Scene
OUTPUTS = PLAN.outputs
SWEEP_CASES = PLAN.sweep_cases
for (
    _key,
    _file,
    _owner,
) in PLAN.shared():  # equal datasets are made once (granular.pipeline.plan)
    logger.info(f"{_key}: {_file}.nc is that of {_owner} (the same parameters)")

with open(
    Path(workflow.current_basedir, "../data/figures.yaml"), encoding="utf-8"
) as _fh:
    FIGURES = yaml.safe_load(
        _fh
    )  # figure name -> input dataset, drawing function, caption
SWEEP_FIGURES = ["stress_vs_N", "walls_vs_mu", "solid_fraction_vs_mu"]


wildcard_constraints:
    scene="|".join(sorted(re.escape(k) for k in SCENES)) or "NONE",
    sweep="|".join(sorted(re.escape(k) for k in SWEEP_CASES)) or "NONE",
    figure="|".join(sorted(re.escape(k) for k in FIGURES)),


def scene_name(wildcards):
    return SCENES[wildcards.scene].name


def stage_params(stage):
    """`params:` of a stage: exactly the scene sections that stage depends on."""
    return lambda wildcards: parameters(SCENES[wildcards.scene], stage)


def code_of(key):
    """`params: code=` of a rule: the fingerprint of its stage's code
    (granular.pipeline.params.STAGE_CODE), so that a change to that code, and only such a
    change, reruns the rule (Snakemake's params trigger)."""
    return stage_code(key).fingerprint


def figure_code_of(wildcards):
    """`params: code=` of a paper figure: the fingerprint of its drawing function's code."""
    return figure_code(FIGURES[wildcards.figure]["function"]).fingerprint


def owner(key, file):
    """The scene folder that makes `file` ("initial", "settled", "compaction", "spheres",
    "field") of scene `key`: its own unless an earlier scene has the same parameters."""
    if file in ("spheres", "field"):  # made from that state with the run's settings
        file = ANALYSIS["spheres"]["state"]
    return PLAN.owner(key, file)


def scene_file(key, file):
    """The path of `file` (as `owner`) of scene `key`."""
    return f"{RESULTS}/{owner(key, file)}/{file}.nc"


def scene_input(file):
    """An `input:` function: `file` of the rule's scene, where it is made."""
    return lambda wildcards: scene_file(wildcards.scene, file)


def figure_input(wildcards):
    return scene_file(wildcards.scene, FIGURES[wildcards.figure]["input"])


def figure_entry(key):
    """A column of the figure table (workflow/data/figures.yaml) for the figure wildcard."""
    return lambda wildcards: FIGURES[wildcards.figure][key]


def scene_targets(name):
    """The files scene `name` wants, from its `outputs`."""
    out = []
    for what in OUTPUTS[name]:
        if what == "figures":
            out += [
                f"{RESULTS}/{owner(name, row['input'])}/figures/{f}.png"
                for f, row in FIGURES.items()
            ]
        elif what == "vtp":
            out += [
                f"{RESULTS}/{owner(name, 'settled')}/settled.vtp",
                f"{RESULTS}/{owner(name, 'compaction')}/final.vtp",
            ]
        else:
            out.append(scene_file(name, what))
    return out


def sweep_cases_compaction(wildcards):
    return [scene_file(key, "compaction") for key, *_ in SWEEP_CASES[wildcards.sweep]]


def sweep_case_coords(wildcards):
    cases = SWEEP_CASES[wildcards.sweep]
    return {
        "friction": [c[1] for c in cases],
        "count": [c[2] for c in cases],
        "seed": [c[3] for c in cases],
    }


def table_scenes():
    """Scenes of this run that the paper's table compares (those with a `reference`)."""
    return PLAN.table


def table_members():
    """`params:` of the table: scene -> [its reference case, its ensemble's seeds], in the
    order of `table_compactions`."""
    return {
        n: [config["scenes"][n]["reference"], list(PLAN.members[n])]
        for n in table_scenes()
    }


def table_compactions(wildcards):
    return [
        scene_file(key, "compaction")
        for n in table_scenes()
        for key in PLAN.members[n].values()
    ]


def member_files(file):
    """`file` of every member of the table scenes' ensembles."""
    return [
        scene_file(k, file) for n in table_scenes() for k in PLAN.members[n].values()
    ]


def dataset_targets():
    """Every netCDF file of this run (for the catalog)."""
    out = []
    chain = ["initial", "settled", "compaction", "spheres", "field"]
    for name in config["run"]:
        out += [t for t in scene_targets(name) if t.endswith(".nc")]
        wants = set(OUTPUTS[name])
        if "figures" in wants:
            out += [scene_file(name, c) for c in chain]
        if "vtp" in wants:
            out += [scene_file(name, c) for c in chain[:3]]
    for sweep, cases in SWEEP_CASES.items():
        out.append(f"{RESULTS}/sweeps/{sweep}/summary.nc")
        out += [scene_file(key, c) for key, *_ in cases for c in chain[:3]]
    if table_scenes():
        out.append(f"{RESULTS}/paper_reference.nc")
        out.append(f"{RESULTS}/tables/stress_ensemble.nc")
        out += [f for c in chain[:3] for f in member_files(c)]
    return sorted(set(out)) + study_dataset_targets()


def all_targets():
    out = [t for name in config["run"] for t in scene_targets(name)]
    for sweep in SWEEP_CASES:
        out += [f"{RESULTS}/sweeps/{sweep}/{f}.png" for f in SWEEP_FIGURES]
    if table_scenes():
        out += [f"{RESULTS}/tables/stress_tensors.{e}" for e in ("csv", "md", "png")]
    out.append(f"{RESULTS}/catalog.csv")
    return out + study_targets()


# The numerical studies (workflow/rules/studies.smk); their settings are the config's
# `studies:` section, defaults in workflow/schemas/config.schema.yaml.
STUDY_SCENES = (
    STUDIES["compaction"]["scenes"]
    if STUDIES["compaction"]["scenes"] is not None
    else table_scenes()
)
for _name in STUDY_SCENES:
    if _name not in SCENES:
        raise ValueError(
            f"config key 'studies.compaction.scenes': {_name!r} is not a scene of this run; "
            f"defined: {', '.join(SCENES) or 'none'}"
        )


def study_compaction_cases():
    """Compaction-study case name -> scene key: compaction_mu{friction}."""
    return {f"compaction_mu{SCENES[n].contact.friction:g}": n for n in STUDY_SCENES}


def study_compaction_settled(wildcards):
    return [scene_file(n, "settled") for n in study_compaction_cases().values()]


STUDY_COMPACTION = (
    {  # the compaction study's params: its cases, their stage parameters, names
        "cases": list(study_compaction_cases()),
        "scenes": {
            c: parameters(SCENES[n], "compact")
            for c, n in study_compaction_cases().items()
        },
        "names": {c: SCENES[n].name for c, n in study_compaction_cases().items()},
    }
)


def study_error_inputs(wildcards=None):
    """The summary's inputs: its row files and, with the table's scenes, their ensembles."""
    out = {"rows": study_row_files()}
    if STUDY_SCENES and table_scenes():
        out["ensemble"] = f"{RESULTS}/tables/stress_ensemble.nc"
    return out


def study_error_ensembles():
    """Compaction-study case -> the table scene whose ensemble gives σ33's spread."""
    return {c: n for c, n in study_compaction_cases().items() if n in table_scenes()}


SENSITIVITY = PLAN.sensitivity  # granular.pipeline.plan.Sensitivity, or None


def sensitivity_runs():
    """The sensitivity study's runs, in the order of its inputs: [variant, scene, seed], the
    baseline (the scenes' whole ensembles) first."""
    runs = [
        ["baseline", n, seed] for n in SENSITIVITY.scenes for seed in PLAN.members[n]
    ]
    return runs + [
        [v, n, seed]
        for v, by_scene in SENSITIVITY.members.items()
        for n, seeds in by_scene.items()
        for seed in seeds
    ]


def sensitivity_key(variant, name, seed):
    if variant == "baseline":
        return PLAN.members[name][seed]
    return SENSITIVITY.members[variant][name][seed]


def sensitivity_files(file):
    """An `input:` function: `file` of every run of `sensitivity_runs`, in its order."""
    return lambda wildcards: [
        scene_file(sensitivity_key(*run), file) for run in sensitivity_runs()
    ]


def study_row_files(wildcards=None):
    out = [f"{STUDY_DIR}/analytic.nc"]
    if STUDY_SCENES:
        out.append(f"{STUDY_DIR}/compaction_dt.nc")
    return out


def study_stability_inputs(wildcards=None):
    out = [f"{STUDY_DIR}/stability_cases.nc"]
    if STUDIES["deep_column"]["enabled"]:
        out.append(f"{STUDY_DIR}/deep_column.nc")
    return out


JANSSEN = STUDIES["janssen"]


def janssen_columns(wildcards=None):
    """The Janssen study's column files, one per lateral wall friction."""
    return [f"{STUDY_DIR}/janssen/mu{mu:g}.nc" for mu in JANSSEN["wall_friction"]]


def study_targets():
    """The studies' final files."""
    if not STUDIES["enabled"]:
        return []
    out = [f"{STUDY_DIR}/error_vs_runtime.{e}" for e in ("nc", "png", "md")]
    out += [f"{STUDY_DIR}/stability.{e}" for e in ("nc", "md")]
    if SENSITIVITY is not None:
        out += [f"{STUDY_DIR}/sensitivity.{e}" for e in ("nc", "md", "png")]
    if JANSSEN["enabled"]:
        out += [f"{STUDY_DIR}/janssen.{e}" for e in ("nc", "md", "png")]
    return out


def study_dataset_targets():
    """Every netCDF file of the studies (for the catalog)."""
    if not STUDIES["enabled"]:
        return []
    out = study_row_files() + study_stability_inputs()
    out += [f"{STUDY_DIR}/error_vs_runtime.nc", f"{STUDY_DIR}/stability.nc"]
    if SENSITIVITY is not None:
        out.append(f"{STUDY_DIR}/sensitivity.nc")
        for c in ("initial", "settled", "compaction"):
            out += sensitivity_files(c)(None)
    if JANSSEN["enabled"]:
        out += janssen_columns() + [f"{STUDY_DIR}/janssen.nc"]
    return sorted(set(out))


# Cluster resources (workflow/profiles/slurm/README.md): threads, mem_mb and runtime (minutes)
# of a job from its scene; a retried job (`attempt` > 1) asks for more time and memory.
def job_threads(stage):
    """`threads:` of a job of `stage` on the scene of its wildcards."""
    return lambda wildcards: job_resources(SCENES[wildcards.scene], stage)["threads"]


def job_resource(stage, key):
    """A `resources:` entry (`mem_mb` or `runtime`) of a job of `stage` on its scene."""

    def value(wildcards, attempt):
        return job_resources(SCENES[wildcards.scene], stage, attempt)[key]

    return value
