from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.pipeline import simulation
from granular.pipeline.params import scene_from_params

scene = scene_from_params(snakemake.params.scene, snakemake.params.name)
simulation.set_job_threads(scene, "settle", snakemake.threads)
simulation.run_settle(scene, snakemake.output[0], launcher=snakemake.resources.get("mpi"),
                      continues=snakemake.input.get("continues"), keep=snakemake.params.keep)
