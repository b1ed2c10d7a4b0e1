from granular.io import paraview
from granular.pipeline.logs import log_to

log_to(snakemake.log[0])
paraview.state_file_to_vtp(snakemake.input.settled, snakemake.output.settled)
paraview.state_file_to_vtp(snakemake.input.final, snakemake.output.final)
