"""What each stage depends on: the scene sections it reads and the code it runs. Its dataset
id hashes both, and a workflow rule's ``params:`` holds both, so a changed parameter or a
changed piece of code reruns exactly the stages that use it."""

from ..io.provenance import code
from ..model.scene import Scene

STAGE_SECTIONS = {
    # generate records the contacts of the initial state, whose forces follow the law
    "generate": ("particles", "material", "contact", "box", "wall_material"),
    "settle": ("particles", "material", "contact", "box", "wall_material", "gravity",
               "integrator", "settle", "guard"),
    "compact": ("material", "contact", "wall_material", "gravity", "integrator", "compact",
                "guard"),
    "trajectory": ("particles", "material", "contact", "box", "wall_material", "gravity",
                   "integrator", "guard"),
}


def parameters(scene, stage, **extra):
    """The parameters of ``stage`` taken from ``scene`` (a JSON-able dict)."""
    m = scene.to_mapping()
    p = {k: m[k] for k in STAGE_SECTIONS[stage]}
    p.update(extra)
    return p


def scene_from_params(params, name):
    """The scene of a workflow rule from its ``params`` (the stage's sections, as given by
    :func:`parameters`); sections a stage does not use keep their defaults."""
    return Scene.from_mapping({**params, "name": name})


STAGE_CODE = {
    "generate": ("granular.pipeline.simulation:run_generate",),
    "settle": ("granular.pipeline.simulation:run_settle",),
    "compact": ("granular.pipeline.simulation:run_compact",),
    "trajectory": ("granular.pipeline.simulation:run_trajectory",),
    "spheres": ("granular.pipeline.analysis:run_spheres",),
    "field": ("granular.pipeline.analysis:run_field",),
    "sweep-summary": ("granular.pipeline.analysis:run_sweep_summary",),
    "paper-reference": ("granular.pipeline.analysis:run_paper_reference",),
    "stress-table": ("granular.pipeline.analysis:run_stress_table",),
    "vtp": ("granular.io.paraview:state_file_to_vtp",),
    "sweep-figures": ("granular.pipeline.figures:run_sweep_figures",),
    "catalog": ("granular.io.catalog:write",),
    "study-analytic": ("granular.studies.error_vs_runtime.stages:run_analytic",),
    "study-compaction": ("granular.studies.error_vs_runtime.stages:run_compaction",),
    "study-error-vs-runtime": ("granular.studies.error_vs_runtime.stages:run_summary",),
    "study-stability-cases": ("granular.studies.stability.stages:run_suite",),
    "study-deep-column": ("granular.studies.stability.stages:run_column",),
    "study-stability-table": ("granular.studies.stability.stages:run_table",),
    "study-sensitivity": ("granular.studies.sensitivity.stages:run_sensitivity",),
    "study-janssen-columns": ("granular.studies.janssen.stages:run_columns",),
    "study-janssen": ("granular.studies.janssen.stages:run_summary",),
}
"""The code of each stage, by its entry points (``"module:function"``): what its fingerprint
follows (:mod:`granular.io.provenance`). A paper figure's is :func:`figure_code`'s."""


def stage_code(key):
    """The :class:`granular.io.provenance.Code` of stage ``key`` of :data:`STAGE_CODE`, or
    ``figure:<function>`` (a paper figure, :func:`figure_code`)."""
    if key.startswith("figure:"):
        return figure_code(key.partition(":")[2])
    return code(key, STAGE_CODE[key])


def figure_code(function):
    """The code of the paper figure drawn by ``function`` of :mod:`granular.plots.paper`."""
    return code(f"figure:{function}", ("granular.pipeline.figures:run_figure",
                                       f"granular.plots.paper:{function}"))
