"""Stress from contact forces, pure computation on states (dicts of arrays) and datasets;
imports only :mod:`granular.model` (never the engine, numba, io or plots).

- :mod:`granular.analysis.stress`    Eq. 1 (volume averaging) and Eq. 2 (wall reactions)
- :mod:`granular.analysis.geometry`  exact volumes: caps, lenses, spheres clipped by walls
- :mod:`granular.analysis.spheres`   representative spheres: porosity and stress
- :mod:`granular.analysis.field`     3-D cubic splines, principal stresses and directions
- :mod:`granular.analysis.sweeps`    the numbers of a sweep's summary
- :mod:`granular.analysis.quantities`  the table's and the field's quantities: names, long
  names, SI units and display (pure data)
- :mod:`granular.analysis.tables`    the paper's comparison table over ensembles
- :mod:`granular.analysis.reading`   the table's section "Reading": why the paper's values
  outside the ensembles' ranges are there, from the studies' datasets
- :mod:`granular.analysis.modes`     an ensemble's best split in two and the chance of its
  gap under one Gaussian
- :mod:`granular.analysis.janssen`   Janssen's saturation of the bottom weight and its fit
- :mod:`granular.analysis.structure`  a packing's structure: coordination, Steinhardt's Q6,
  crystal-like particles, the lateral walls' density profiles
"""
