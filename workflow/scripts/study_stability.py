from granular.pipeline.logs import log_to
from granular.studies.stability import stages

log_to(snakemake.log[0])
stages.run_table(list(snakemake.input), snakemake.output.nc, snakemake.output.md)
