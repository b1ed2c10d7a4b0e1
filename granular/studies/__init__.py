"""Numerical studies of the engine (issue 5): error against run time of the two integrators
(:mod:`granular.studies.analytic`) and the stability suite on stiff and extreme scenes
(:mod:`granular.studies.stability`).

Both write their results as project datasets (:func:`granular.datasets.write`, with
provenance); every number of their figures and tables is read back from those datasets.
"""
