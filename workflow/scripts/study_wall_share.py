from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.wall_share.stages import run_wall_share

p, out = snakemake.params, snakemake.output
runs = [(v, scene, seed, c) for (v, scene, seed), c in zip(p.runs, snakemake.input.compaction)]
run_wall_share(runs, snakemake.input.reference, p.cases, p.laws, out.nc, out.md, out.png)
