# granular: the paper's DEM stress analysis as a workflow (docs/architecture.md, "Data flow").
# `snakemake -c all` runs every scene of config/config.yaml; `--configfile config/smoke.yaml`
# runs the tiny CI scene.
from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/analyse.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/studies.smk"
include: "workflow/rules/outputs.smk"


# small bookkeeping rules run where Snakemake runs, never as cluster jobs
localrules:
    all,
    catalog,
    paper_reference,
    stress_table,


rule all:
    input:
        PLAN.targets(),
