from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.sensitivity import stages

p, out = snakemake.params, snakemake.output
runs = [(v, scene, seed, settled, compaction) for (v, scene, seed), settled, compaction
        in zip(p.runs, snakemake.input.settled, snakemake.input.compaction)]
stages.run_sensitivity(runs, p.variants, p.radii, p.seeds, p.spheres, p.field["spacing"],
                       out.nc, out.md, out.png)
