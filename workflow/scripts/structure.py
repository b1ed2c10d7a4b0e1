from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.studies.structure.member import measure_file

measure_file(snakemake.input[0], snakemake.output[0])
