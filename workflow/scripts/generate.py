from granular.pipeline import simulation
from granular.pipeline.logs import log_to
from granular.pipeline.params import scene_from_params

log_to(snakemake.log[0])
scene = scene_from_params(snakemake.params.scene, snakemake.params.name)
simulation.run_generate(scene, snakemake.output[0])
