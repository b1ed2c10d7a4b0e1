from granular.pipeline import postprocess
from granular.pipeline.logs import log_to

log_to(snakemake.log[0])
postprocess.run_paper_reference(snakemake.input[0], snakemake.output[0])
