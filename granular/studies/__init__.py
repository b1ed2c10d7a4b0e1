"""Nine studies of the engine and of the paper's results:

- :mod:`granular.studies.error_vs_runtime`  error against run time of the two integrators
- :mod:`granular.studies.stability`         the stability suite on stiff and extreme scenes
- :mod:`granular.studies.sensitivity`       the sensitivity of the paper's table to the
  inputs the paper leaves open (box, end of settling, sphere radius)
- :mod:`granular.studies.engines`           the table's scenes on both engines, this
  project's and LAMMPS
- :mod:`granular.studies.janssen`           Janssen's columns: walls of their own friction
- :mod:`granular.studies.structure`         the structure of the table's packings (order,
  coordination, wall layering) against their stresses
- :mod:`granular.studies.wall_share`        the frictional table scene over the variants of
  the tangential law: what sets the lateral walls' share of the weight
- :mod:`granular.studies.box_fit`           the box the paper used, fitted over a grid of
  boxes against the paper's strains and stresses
- :mod:`granular.studies.scenes`            the hand-placed scenes the studies share
- :mod:`granular.studies.written`           a study's dataset, Markdown and figure, written
  one way

Each writes its results as project datasets (:func:`granular.io.datasets.write`, with
provenance); every number of their figures and tables is read back from those datasets.
"""
