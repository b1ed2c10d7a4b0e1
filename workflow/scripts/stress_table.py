from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.pipeline import postprocess
from granular.pipeline.registry import READ_STUDIES

files = iter(snakemake.input.compaction)  # the members' files, scene by scene, seed by seed
scenes = {name: (case, {seed: next(files) for seed in seeds})
          for name, (case, seeds) in snakemake.params.members.items()}
out = snakemake.output
postprocess.run_stress_table(scenes, snakemake.input.reference, out.nc, out.csv, out.md,
                             out.png,
                             studies={k: snakemake.input.get(k) for k in READ_STUDIES})
