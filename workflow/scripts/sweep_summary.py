from granular import stages

stages.log_to(snakemake.log[0])
stages.run_sweep_summary(snakemake.input, snakemake.output[0], **snakemake.params.coords)
