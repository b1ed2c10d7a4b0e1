from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.pipeline import postprocess

postprocess.run_sweep_summary(snakemake.input, snakemake.output[0], **snakemake.params.coords)
