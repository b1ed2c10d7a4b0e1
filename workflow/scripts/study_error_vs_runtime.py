from granular.pipeline.logs import log_to
from granular.studies.error_vs_runtime import stages

log_to(snakemake.log[0])
out = snakemake.output
stages.run_summary(list(snakemake.input.rows), out.nc, out.png, out.md,
                   ensemble=snakemake.input.get("ensemble"),
                   ensembles=snakemake.params.ensembles)
