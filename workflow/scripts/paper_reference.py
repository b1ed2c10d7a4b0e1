from granular import stages

stages.log_to(snakemake.log[0])
stages.run_paper_reference(snakemake.input[0], snakemake.output[0])
