from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.error_vs_runtime import stages

stages.run_analytic(snakemake.output[0], repeat=snakemake.params.repeat)
