from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.error_vs_runtime import stages

out = snakemake.output
stages.run_summary(list(snakemake.input.rows), out.nc, out.png, out.md,
                   ensemble=snakemake.input.get("ensemble"),
                   ensembles=snakemake.params.ensembles)
