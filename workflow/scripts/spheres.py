from granular import stages

stages.log_to(snakemake.log[0])
stages.run_spheres(snakemake.input[0], snakemake.output[0], snakemake.params.spacing,
                   snakemake.params.radius)
