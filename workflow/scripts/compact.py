from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.pipeline import simulation
from granular.pipeline.params import scene_from_params

scene = scene_from_params(snakemake.params.scene, snakemake.params.name)
simulation.set_job_threads(scene, "compact", snakemake.threads)
simulation.run_compact(scene, snakemake.input[0], snakemake.output[0],
                        launcher=snakemake.resources.get("mpi"))
