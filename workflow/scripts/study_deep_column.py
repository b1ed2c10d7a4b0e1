from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.stability import stages

stages.run_column(snakemake.output[0], count=snakemake.params.n_particles,
                  duration=snakemake.params.duration)
