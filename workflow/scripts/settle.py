from granular import stages

stages.log_to(snakemake.log[0])
stages.set_threads(snakemake.threads)
scene = stages.scene_from_params(snakemake.params.scene, snakemake.params.name)
stages.run_settle(scene, snakemake.output[0], initial=snakemake.input[0])
