from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.pipeline.params import scene_from_params
from granular.studies.error_vs_runtime import stages

p = snakemake.params
scenes = {case: (scene_from_params(p.scenes[case], p.names[case]), settled)
          for case, settled in zip(p.cases, snakemake.input)}
stages.run_compaction(scenes, snakemake.output[0], duration=p.duration)
