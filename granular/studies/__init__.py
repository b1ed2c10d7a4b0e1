"""Numerical studies of the engine: error against run time of the two integrators
(:mod:`granular.studies.error_vs_runtime`) and the stability suite on stiff and extreme
scenes (:mod:`granular.studies.stability`); :mod:`granular.studies.scenes` holds the
hand-placed scenes both use.

Both write their results as project datasets (:func:`granular.io.datasets.write`, with
provenance); every number of their figures and tables is read back from those datasets.
"""
