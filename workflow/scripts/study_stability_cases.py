from granular.pipeline.logs import log_to
from granular.studies.stability import stages

log_to(snakemake.log[0])
stages.run_suite(snakemake.output[0], duration=snakemake.params.duration)
