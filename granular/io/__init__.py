"""Files of the project: what it writes and reads, with units and provenance.

- :mod:`granular.io.variables`  the one table of every variable written: dims, units, long name
- :mod:`granular.io.datasets`   the netCDF datasets (contract, provenance, atomic writes) and
  their builders: states, settling, compaction, trajectories, spheres, field, sweep summary,
  the paper's reference values
- :mod:`granular.io.provenance` which code made a dataset: a fingerprint of the sources a
  stage depends on, and the checkout's git commit
- :mod:`granular.io.catalog`    the catalog of a results folder and a dataset's lineage
- :mod:`granular.io.paraview`   states as VTK XML PolyData (``.vtp``) for ParaView

Nothing is imported here: :mod:`granular.io.paraview` loads VTK. This layer reads and builds
datasets; it imports :mod:`granular.model` and :mod:`granular.analysis`, never the engine or
numba.
"""
