from granular import catalog, stages

stages.log_to(snakemake.log[0])
catalog.write(snakemake.params.results, snakemake.output[0])
