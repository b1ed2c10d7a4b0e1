from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.pipeline.figures import run_figure

run_figure(snakemake.params.function, snakemake.input[0], snakemake.output[0])
