"""The structure of the table's packings, and whether it explains their stresses: per
member of the table's ensembles the coordination, Steinhardt's Q6, the crystal-like
fraction and the layering at the lateral walls (:mod:`granular.analysis.structure`),
beside the member's Eq. 1 stresses at the table's time; whether a scene's sigma_11 splits
into two modes and which structural number separates them.

Units: stresses Pa (compression negative); the structure's numbers 1; distances m.

Modules: :mod:`.summary` (the dataset and the statistics of the modes), :mod:`.report` (the
Markdown), :mod:`.member` (one packing's ``structure.nc``), :mod:`.stages` (the study over
a list of members); the figure is :func:`granular.plots.studies.structure`.
"""
