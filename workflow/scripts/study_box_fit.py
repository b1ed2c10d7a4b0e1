from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.box_fit.stages import run_box_fit

p, out = snakemake.params, snakemake.output
runs = [(box, scene, seed, compaction)
        for (box, scene, seed), compaction in zip(p.runs, snakemake.input.compaction)]
run_box_fit(runs, p.today, p.references, p.quantities, snakemake.input.reference, out.nc,
            out.md, out.png)
