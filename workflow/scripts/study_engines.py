from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.engines import stages

runs = [(e, scene, seed, compaction)
        for (e, scene, seed), compaction in zip(snakemake.params.runs, snakemake.input.compaction)]
stages.run_engines(runs, snakemake.output.nc, snakemake.output.md, snakemake.output.png)
