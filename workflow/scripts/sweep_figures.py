from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

import os

from granular.pipeline.figures import run_sweep_figures

run_sweep_figures(snakemake.input[0], os.path.dirname(snakemake.output[0]))
