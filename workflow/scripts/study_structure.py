from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.structure.stages import run_structure

members = [(scene, seed, structure, compaction) for (scene, seed), structure, compaction
           in zip(snakemake.params.members, snakemake.input.structure, snakemake.input.compaction)]
out = snakemake.output
run_structure(members, out.nc, out.md, out.png)
