from granular.pipeline import analysis
from granular.pipeline.logs import log_to

log_to(snakemake.log[0])
scenes = dict(zip(snakemake.params.scenes, zip(snakemake.input.compaction,
                                               snakemake.params.references)))
analysis.run_stress_table(scenes, snakemake.input.reference, snakemake.output.csv,
                          snakemake.output.md)
