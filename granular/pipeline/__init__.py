"""The workflow's stages as file-to-file steps, and what the workflow needs around them.

- :mod:`granular.pipeline.registry`    every stage declared once: code, sections, outputs, resources
- :mod:`granular.pipeline.plan`        every scene of a config validated before any job; the jobs
- :mod:`granular.pipeline.simulation`  generate, settle, compact, trajectory (either engine)
- :mod:`granular.pipeline.imported`    another code's dumps as a state or compaction file
- :mod:`granular.pipeline.postprocess` spheres, field, sweep summaries, the paper's table
- :mod:`granular.pipeline.figures`     the paper's figures and the sweep figures
- :mod:`granular.pipeline.params`      a stage's parameters from its scene, its code
- :mod:`granular.pipeline.checkpoint`  the checkpoint file of a long stage
- :mod:`granular.pipeline.resources`   what a job asks a cluster for
- :mod:`granular.pipeline.logs`        a job's log file

Only :mod:`granular.pipeline.simulation` imports the engine's kernels (and numba): the
analysis, import and figure jobs stay numba-free (``tests/test_architecture.py``). Nothing
is imported here.
"""
