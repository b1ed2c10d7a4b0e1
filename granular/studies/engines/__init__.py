"""The paper's two scenes run by both engines, this project's and LAMMPS: every quantity of the
table (:data:`granular.analysis.quantities.QUANTITIES`) per engine, and their difference in
units of the ensemble's standard deviation.

Units: SI in the dataset; differences in units of this project's ensemble standard deviation
(1).

Both engines run velocity Verlet at the same explicit dt (``studies.engines.dt``) from the same
generated grids (the first ``studies.engines.seeds`` seeds of each table scene), so a member of
one engine and the member of the other with the seed start alike and the comparison is
paired, as the sensitivity study's (:func:`granular.studies.sensitivity.summary.shift`). A
difference within two standard errors of zero is noise; one beyond is explained by a stated
departure of the LAMMPS mapping (docs/lammps.md) or reported as a finding. Further LAMMPS
rank counts (``studies.engines.ranks``) add members run on that many MPI ranks, compared the
same way: MPI runs are not promised to be bit-identical, so they are compared in the
ensemble's statistics.

Modules: :mod:`.summary` (the dataset), :mod:`.report` (the Markdown), :mod:`.stages` (the
workflow's file-to-file step); the figure is :func:`granular.plots.studies.engines`.
"""
