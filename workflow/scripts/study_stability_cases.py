from granular import stages
from granular.studies import stability

stages.log_to(snakemake.log[0])
stability.run_suite(snakemake.output[0], duration=snakemake.params.duration)
