from granular import stages
from granular.studies import stability

stages.log_to(snakemake.log[0])
stability.run_column(snakemake.output[0], count=snakemake.params.n_particles,
                     duration=snakemake.params.duration)
