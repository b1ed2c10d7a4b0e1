from granular import stages

stages.log_to(snakemake.log[0])
stages.set_threads(snakemake.threads)
scene = stages.scene_from_params(snakemake.params.scene, snakemake.params.name)
stages.run_compact(scene, snakemake.input[0], snakemake.output[0])
