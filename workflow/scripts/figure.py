import xarray as xr

from granular import figures, stages

stages.log_to(snakemake.log[0])
with xr.open_dataset(snakemake.input[0]) as ds:
    getattr(figures, snakemake.params.figure)(ds.load(), snakemake.output[0])
