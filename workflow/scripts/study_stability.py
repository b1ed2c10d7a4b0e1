from granular import stages
from granular.studies import stability

stages.log_to(snakemake.log[0])
stability.run_table(list(snakemake.input), snakemake.output.nc, snakemake.output.md)
