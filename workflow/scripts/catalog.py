from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

import os

from granular.io import catalog

catalog.write(os.path.dirname(snakemake.output[0]), snakemake.output[0])
