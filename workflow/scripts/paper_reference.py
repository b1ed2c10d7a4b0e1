from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.pipeline import postprocess

postprocess.run_paper_reference(snakemake.input[0], snakemake.output[0])
