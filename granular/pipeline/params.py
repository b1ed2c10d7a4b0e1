"""The parameters of each stage: the scene sections it depends on, which are what its
dataset id hashes and what a workflow rule's ``params:`` holds (so a changed parameter
reruns exactly the stages that use it)."""

from ..model.scene import Scene

STAGE_SECTIONS = {
    "generate": ("particles", "material", "box"),
    "settle": ("particles", "material", "contact", "box", "gravity", "integrator", "settle",
               "guard"),
    "compact": ("material", "contact", "gravity", "integrator", "compact", "guard"),
    "trajectory": ("particles", "material", "contact", "box", "gravity", "integrator", "guard"),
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
