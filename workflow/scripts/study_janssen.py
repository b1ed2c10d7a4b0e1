from granular.pipeline.logs import log_to
from granular.studies.janssen import stages

log_to(snakemake.log[0])
stages.run_summary(snakemake.input, snakemake.output.nc, snakemake.output.md,
                   snakemake.output.png)
