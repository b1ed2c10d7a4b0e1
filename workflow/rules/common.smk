# Config validation, the scenes of the run and every target/lookup function: the rule files
# carry no other Python logic.
from snakemake.utils import validate

from granular.config import plan
from granular.stages import parameters

validate(config, "../schemas/config.schema.yaml")

RESULTS = config["results"]
ANALYSIS = config["analysis"]

# every scene is validated before anything runs, so a bad value stops the workflow at once
PLAN = plan(config)
SCENES = PLAN.scenes  # scene key (its folder below RESULTS) -> Scene
OUTPUTS = PLAN.outputs
SWEEP_CASES = PLAN.sweep_cases


wildcard_constraints:
    scene="|".join(sorted(re.escape(k) for k in SCENES)) or "NONE",
    sweep="|".join(sorted(re.escape(k) for k in SWEEP_CASES)) or "NONE",


def scene_name(wildcards):
    return SCENES[wildcards.scene].name


def stage_params(stage):
    """`params:` of a stage: exactly the scene sections that stage depends on."""
    return lambda wildcards: parameters(SCENES[wildcards.scene], stage)


FIGURES = ["fig2_settling", "fig3-6_assembly", "fig4-7_reactions", "fig5-8_stresses",
           "fig9_sigma33", "fig10_sigma1"]
SWEEP_FIGURES = ["stress_vs_N", "walls_vs_mu", "solid_fraction_vs_mu"]


def scene_targets(name):
    """The files scene `name` wants, from its `outputs`."""
    out = []
    for what in OUTPUTS[name]:
        if what == "figures":
            out += [f"{RESULTS}/{name}/figures/{f}.png" for f in FIGURES]
        elif what == "vtp":
            out += [f"{RESULTS}/{name}/{s}.vtp" for s in ("settled", "final")]
        else:
            out.append(f"{RESULTS}/{name}/{what}.nc")
    return out


def sweep_cases_compaction(wildcards):
    return [f"{RESULTS}/{key}/compaction.nc" for key, *_ in SWEEP_CASES[wildcards.sweep]]


def sweep_case_coords(wildcards):
    cases = SWEEP_CASES[wildcards.sweep]
    return {"friction": [c[1] for c in cases], "count": [c[2] for c in cases],
            "seed": [c[3] for c in cases]}


def table_scenes():
    """Scenes of this run that the paper's table compares (those with a `reference`)."""
    return [n for n in config["run"] if config["scenes"][n]["reference"]]


def dataset_targets():
    """Every netCDF file of this run (for the catalog)."""
    out = []
    for name in config["run"]:
        out += [t for t in scene_targets(name) if t.endswith(".nc")]
        wants = set(OUTPUTS[name])
        chain = ["initial", "settled", "compaction", "spheres", "field"]
        if wants & {"figures"}:
            out += [f"{RESULTS}/{name}/{c}.nc" for c in chain]
        if wants & {"vtp"}:
            out += [f"{RESULTS}/{name}/{c}.nc" for c in chain[:3]]
    for sweep, cases in SWEEP_CASES.items():
        out.append(f"{RESULTS}/sweeps/{sweep}/summary.nc")
        out += [f"{RESULTS}/{key}/{c}.nc" for key, *_ in cases
                for c in ("initial", "settled", "compaction")]
    if table_scenes():
        out.append(f"{RESULTS}/paper_reference.nc")
    return sorted(set(out))


def all_targets():
    out = [t for name in config["run"] for t in scene_targets(name)]
    for sweep in SWEEP_CASES:
        out += [f"{RESULTS}/sweeps/{sweep}/{f}.png" for f in SWEEP_FIGURES]
    if table_scenes():
        out += [f"{RESULTS}/tables/stress_tensors.{e}" for e in ("csv", "md")]
    out.append(f"{RESULTS}/catalog.csv")
    return out


# Cluster resources (workflow/profiles/slurm, README "Running on a SLURM cluster"): threads,
# mem_mb and runtime (minutes) of a job from its scene, granular.resources.job_resources;
# a retried job (`attempt` > 1) asks for more time and memory.
from granular.resources import job_resources


def job_threads(stage):
    """`threads:` of a job of `stage` on the scene of its wildcards."""
    return lambda wildcards: job_resources(SCENES[wildcards.scene], stage)["threads"]


def job_resource(stage, key):
    """A `resources:` entry (`mem_mb` or `runtime`) of a job of `stage` on its scene."""
    def value(wildcards, attempt):
        return job_resources(SCENES[wildcards.scene], stage, attempt)[key]
    return value
