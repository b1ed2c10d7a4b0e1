from granular.pipeline.logs import log_to
from granular.studies.error_vs_runtime import stages

log_to(snakemake.log[0])
stages.run_analytic(snakemake.output[0], repeat=snakemake.params.repeat)
