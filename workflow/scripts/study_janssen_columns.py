from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.janssen import stages

p = snakemake.params
stages.run_columns(snakemake.output[0], p.side, p.heights, float(snakemake.wildcards.wall_friction),
                   p.particle_friction, p.seed, p.max_time)
