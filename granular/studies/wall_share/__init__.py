"""What sets the lateral walls' share of the weight: the frictional table scenes over the
variants of the tangential law (``contact.tangential``, docs/physics.md, "Tangential law
variants"), each variant on the first seeds of the scene's ensemble, beside the scene's own
members and the paper's values (``results/studies/wall_share.*``).

- :mod:`~granular.studies.wall_share.summary`  the dataset: every run's table quantities and
                                               each variant's paired difference
- :mod:`~granular.studies.wall_share.report`   its Markdown, from the dataset only
- :mod:`~granular.studies.wall_share.stages`   the workflow's file-to-file step
"""
