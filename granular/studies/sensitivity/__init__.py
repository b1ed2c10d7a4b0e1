"""Sensitivity of the paper's table to what the paper leaves open: the box (its dimensions
are inferred), when the settling counts as finished, and the representative spheres' radius.

Units: SI in the dataset; shifts in units of the ensemble's standard deviation (1).

Each variant (``studies.sensitivity.variants``: overrides of a table scene, such as a box of
the same area and another aspect, or a lower settling threshold; or a sphere radius of
``sphere_radii``) runs on the first seeds of the scene's ensemble. For every quantity of the
table (:data:`granular.analysis.tables.QUANTITIES`) and of the stress field on its
mid-section (:data:`granular.analysis.field.FIELD_QUANTITIES`) the study compares the
variant with the baseline (the scene's own ensemble) seed by seed:

    shift = mean_k (v_k - b_k) / s_ens,   se = std_k (v_k - b_k) / sqrt(n) / s_ens

with s_ens the standard deviation of the quantity over the whole ensemble. A shift within
2 se of zero is noise; one of at least one s_ens, and beyond 2 se, matters: that input moves
the quantity by more than the packing's own spread. A sphere-radius variant changes only the
field's quantities (the table's come from the walls and the whole box).

Modules: :mod:`.summary` (the dataset and the shifts), :mod:`.report` (the Markdown),
:mod:`.stages` (the workflow's file-to-file step); the figure is
:func:`granular.plots.studies.sensitivity`.
"""
