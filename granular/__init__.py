"""granular: DEM stress analysis of granular material (Balevičius & Markauskas, 2007).

The package by layer; imports run downwards only (docs/architecture.md):

- :mod:`granular.sources`   the package's import graph, read from its sources (base layer)
- :mod:`granular.model`     scenes (validated parameters, schema), generation, sweeps, materials,
  time step
- :mod:`granular.analysis`  stress (Eq. 1, Eq. 2), exact volumes, representative spheres, field,
  tables, Janssen's fit
- :mod:`granular.engine`    the DEM engine and its numba kernels (the only user of numba)
- :mod:`granular.lammps`    LAMMPS as a second engine under MPI; the one reader of LAMMPS and
  LIGGGHTS dumps, for its runs and for imports (beside the engine)
- :mod:`granular.io`        datasets (contract, provenance, atomic writes), catalog, ParaView
- :mod:`granular.plots`     the paper's figures, sweep and study figures
- :mod:`granular.pipeline`  the file-to-file stages the workflow runs, checkpoints, the plan
- :mod:`granular.studies`   error against run time, the stability suite, the sensitivity of the
  table, Janssen's columns
- :mod:`granular.cli`       ``granular run`` and friends
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("granular")
except PackageNotFoundError:      # run from a source tree that is not installed
    __version__ = "0+unknown"
