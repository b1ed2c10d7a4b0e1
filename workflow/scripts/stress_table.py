from granular import stages

stages.log_to(snakemake.log[0])
stages.run_stress_table(dict(zip(snakemake.params.scenes, zip(snakemake.input.compaction,
                                                              snakemake.params.references))),
                        snakemake.input.reference, snakemake.output.csv, snakemake.output.md)
