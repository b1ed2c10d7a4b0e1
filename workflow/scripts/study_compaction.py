from granular import stages
from granular.studies import analytic

stages.log_to(snakemake.log[0])
p = snakemake.params
scenes = {case: (stages.scene_from_params(p.scenes[case], p.names[case]), settled)
          for case, settled in zip(p.cases, snakemake.input)}
analytic.run_compaction(scenes, snakemake.output[0], duration=p.duration)
