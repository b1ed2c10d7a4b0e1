from granular import stages
from granular.studies import analytic

stages.log_to(snakemake.log[0])
analytic.run_analytic(snakemake.output[0], repeat=snakemake.params.repeat)
