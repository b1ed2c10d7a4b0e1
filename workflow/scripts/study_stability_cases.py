from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.stability import stages

stages.run_suite(snakemake.output[0], duration=snakemake.params.duration)
