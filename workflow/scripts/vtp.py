from granular.pipeline.logs import log_to

log_to(snakemake.log[0])

from granular.io import paraview

paraview.state_file_to_vtp(snakemake.input.settled, snakemake.output.settled)
paraview.state_file_to_vtp(snakemake.input.final, snakemake.output.final)
