from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.janssen import stages

stages.run_summary(snakemake.input, snakemake.output.nc, snakemake.output.md,
                   snakemake.output.png)
