"""What each stage depends on: the scene sections it reads and the code it runs (both declared in
:mod:`granular.pipeline.registry`). Its dataset id hashes both, and a workflow rule's
``params:`` holds both, so a changed parameter or a changed piece of code reruns exactly the
stages that use it."""

from ..io.provenance import code
from ..lammps import version as lammps_version
from ..model.scene import DEFAULT_ENGINE, DEFAULT_TANGENTIAL, Scene
from .registry import STAGE_CODE, STAGE_SECTIONS


def parameters(scene, stage, **extra):
    """The parameters of ``stage`` taken from ``scene`` (a JSON-able dict). The ``engine``
    section counts only when it is not this project's engine
    (:data:`granular.model.scene.DEFAULT_ENGINE`), and ``contact.tangential`` only when it is
    not this project's tangential law (:data:`granular.model.scene.DEFAULT_TANGENTIAL`), so
    that ids made before they existed stay; a lammps run's adds LAMMPS' version."""
    m = scene.to_mapping()
    if scene.contact.tangential == DEFAULT_TANGENTIAL:
        del m["contact"]["tangential"]
    p = {k: m[k] for k in STAGE_SECTIONS[stage]
         if not (k == "engine" and scene.engine == DEFAULT_ENGINE)}
    if "engine" in p and scene.engine.name == "lammps":
        p["engine"] = {**p["engine"], "lammps_version": lammps_version()}
    p.update(extra)
    return p


STOP_RULE = ("kinetic_energy_threshold", "energy", "window")
"""The keys of a scene's ``settle`` section that decide only when a settling stops."""


def trajectory(params):
    """A settle's parameters (:func:`parameters` of ``settle``) less its :data:`STOP_RULE`:
    equal for two settlings that follow one trajectory, one stopping after the other."""
    return {**params, "settle": {k: v for k, v in params["settle"].items()
                                 if k not in STOP_RULE}}


def scene_from_params(params, name):
    """The scene of a workflow rule from its ``params`` (the stage's sections, as given by
    :func:`parameters`, LAMMPS' version left out); sections a stage does not use keep their
    defaults."""
    params = dict(params)
    if "engine" in params:
        params["engine"] = {k: v for k, v in params["engine"].items() if k != "lammps_version"}
    return Scene.from_mapping({**params, "name": name})


def stage_code(key, sources=None):
    """The :class:`granular.io.provenance.Code` of stage ``key`` of
    :data:`granular.pipeline.registry.STAGE_CODE`, or ``figure:<function>`` (a paper figure,
    :func:`figure_code`); ``sources``: the package's :func:`granular.sources.signature`,
    when the caller took it already."""
    if key.startswith("figure:"):
        return figure_code(key.partition(":")[2], sources)
    return code(key, STAGE_CODE[key], sources=sources)


def figure_code(function, sources=None):
    """The code of the paper figure drawn by ``function`` of :mod:`granular.plots.paper`."""
    return code(f"figure:{function}", ("granular.pipeline.figures:run_figure",
                                       f"granular.plots.paper:{function}"), sources=sources)
