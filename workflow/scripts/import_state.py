from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.pipeline.imported import run_import
from granular.pipeline.params import scene_from_params

p = snakemake.params
scene = scene_from_params(p.scene, p.name)
run_import(p.kind, scene, list(snakemake.input.atoms), list(snakemake.input.pairs),
           snakemake.output[0], p.dt)
