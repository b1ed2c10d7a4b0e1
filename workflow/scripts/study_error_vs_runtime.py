from granular import stages
from granular.studies import analytic

stages.log_to(snakemake.log[0])
out = snakemake.output
analytic.run_summary(list(snakemake.input), out.nc, out.png, out.md)
