import os

import xarray as xr

from granular import figures, stages

stages.log_to(snakemake.log[0])
with xr.open_dataset(snakemake.input[0]) as ds:
    figures.sweep_figures(ds.load(), os.path.dirname(snakemake.output[0]))
