# Lookups only: the config validated, the run's plan (granular.pipeline.plan) and the functions
# that hand a rule its outputs, inputs, params and resources from its stage's registry entry
# (granular.pipeline.registry). The logic is in the package, tested there.
from pathlib import Path

import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from granular.pipeline.plan import plan
from granular.pipeline.registry import STAGES
from granular.pipeline.resources import job_priority, job_resources, local_threads

validate(config, "../schemas/config.schema.yaml")

RESULTS = config["results"]
FIGURES = yaml.safe_load(
    Path(workflow.current_basedir, "../data/figures.yaml").read_text(encoding="utf-8")
)
# every scene is validated before anything runs, so a bad value stops the workflow at once
PLAN = plan(config, FIGURES)
for _key, _file, _owner in PLAN.shared():
    logger.info(f"{_key}: {_file}.nc is that of {_owner} (the same parameters)")


wildcard_constraints:
    scene=PLAN.scene_pattern(),
    sweep="|".join(sorted(re.escape(k) for k in PLAN.sweep_cases)) or "NONE",
    figure="|".join(sorted(re.escape(k) for k in FIGURES)) or "NONE",


def _in_results(template):
    return f"{RESULTS}/{template}"


def outputs(stage):
    """`output:` of a rule: its stage's outputs, those in the report with their captions."""
    s = STAGES[stage]
    out = {}
    for name, template in s.outputs.items():
        out[name] = _in_results(template)
        if name in s.report:
            caption, category = s.report[name]
            out[name] = report(
                out[name], caption=f"../report/{caption}", category=category
            )
    return out


def log_of(stage):
    return _in_results(STAGES[stage].log)


def benchmark_of(stage):
    return _in_results(STAGES[stage].benchmark)


def inputs(stage):
    """`input: unpack(...)`: the job's named inputs from the plan."""
    return lambda wildcards: PLAN.inputs(stage, **wildcards)


def params(stage):
    """`params: **params(...)`: each of the stage's params, from the plan."""
    return {
        name: lambda wildcards, name=name: PLAN.params(stage, **wildcards)[name]
        for name in PLAN.param_names(stage)
    }


def _local_cores():
    """The cores of a local run; None on a cluster and in a cluster's job."""
    if not workflow.local_exec or workflow.remote_exec:
        return None
    try:
        return workflow.cores
    except WorkflowError:  # no --cores (a dry run)
        return None


LOCAL_CORES = _local_cores()


def threads_of(stage):
    """`threads:` of a job of a scene stage: its resources' threads, at most half a local
    run's cores (granular.pipeline.resources.local_threads)."""
    return lambda wildcards: local_threads(
        PLAN.scenes[wildcards.scene], stage, LOCAL_CORES
    )


def resources_of(stage):
    """`resources: **resources_of(...)`: mem_mb and runtime (minutes) of a job of a scene
    stage from its scene; a retried job (`attempt` > 1) asks for more. A LAMMPS job on
    several ranks adds tasks, cpus_per_task and `mpi`, the command that starts its ranks
    (config `mpi_launcher`; "auto": granular.lammps.runs.launcher_command chooses); None
    leaves a resource out."""

    def entry(key):
        return lambda wildcards, attempt: job_resources(
            PLAN.scenes[wildcards.scene], stage, attempt
        )[key]

    def mpi(wildcards, attempt):
        tasks = job_resources(PLAN.scenes[wildcards.scene], stage, attempt)["tasks"]
        return config["mpi_launcher"] if tasks else None

    keys = ("mem_mb", "runtime", "tasks", "cpus_per_task")
    return {**{key: entry(key) for key in keys}, "mpi": mpi}


def priority_of(stage):
    """`priority:` of a job of a simulating stage: its scene's chain's kernel seconds."""
    return lambda wildcards: job_priority(PLAN.scenes[wildcards.scene], stage)
