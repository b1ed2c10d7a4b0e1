from granular.pipeline.logs import log_to
from granular.studies.stability import stages

log_to(snakemake.log[0])
stages.run_column(snakemake.output[0], count=snakemake.params.n_particles,
                  duration=snakemake.params.duration)
