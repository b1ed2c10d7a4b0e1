"""The box the paper used, which it does not state: the table's scenes run on a small grid of
boxes (areas and aspects about today's inferred 0.7 x 0.6 m), a linear model of each of the
paper's observables over the box's log area and log aspect, and the box that brings the
models nearest the paper's values, with its uncertainty and whether the evidence is clear.

Units: SI in the dataset (m, m2, Pa, 1); residuals in units of each observable's spread (1).

An observable is a scene's quantity that the paper reports and the config fits
(``studies.box_fit.quantities``: the vertical strain, sigma_11, sigma_22 and sigma_33 of
Eq. 1 and the lateral walls' share; the share only at mu = 0.3, where the paper gives it).
Each box runs the first ``studies.box_fit.seeds`` seeds of each scene; today's box is the
scenes' own ensembles. The model, the spread and the fit are in :mod:`.summary`'s docstring
and docs/physics.md, "The box".

Modules: :mod:`.summary` (the models, the fit and the dataset), :mod:`.report` (the
Markdown), :mod:`.stages` (the workflow's file-to-file step); the figure is
:func:`granular.plots.studies.box_fit`.
"""
