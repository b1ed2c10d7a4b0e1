"""The workflow's run plan: every scene of a (schema-validated) config, built and checked
before any job runs.

The config's structure is validated by Snakemake against ``workflow/schemas/config.schema.yaml``
(which also fills its defaults); :func:`plan` then validates every scene mapping with
granular's scene schema and cross-checks the names, so that a wrong value anywhere stops the
workflow at once with a message naming its config key.
"""

from dataclasses import dataclass, field

import math

from ..model.sweep import case_scene, cases
from ..model.memory import ResourceError, check_memory
from ..model.scene import Scene, SceneError


class ConfigError(SceneError):
    """A config value that is not allowed; the message names its key."""


@dataclass
class Plan:
    """The scenes of a run: ``scenes`` maps a scene key (its folder below the results) to its
    Scene, ``outputs`` a named scene to what it wants, ``sweep_cases`` a sweep to its cases
    ``(key, friction, count, seed)``."""
    base: Scene
    scenes: dict = field(default_factory=dict)
    outputs: dict = field(default_factory=dict)
    sweep_cases: dict = field(default_factory=dict)


def _scene(where, mapping, base=None):
    try:
        return base.updated(mapping) if base is not None else Scene.from_mapping(mapping)
    except SceneError as err:
        raise ConfigError(f"config key '{where}': {err}") from None


def _check_names(key, names, defined):
    for name in names:
        if name not in defined:
            raise ConfigError(f"config key '{key}': {name!r} is not defined; "
                              f"defined: {', '.join(defined) or 'none'}")


def _check_finite(node, path=()):
    """JSON schema lets NaN and inf through its range checks: refuse them anywhere."""
    if isinstance(node, dict):
        for k, v in node.items():
            _check_finite(v, path + (str(k),))
    elif isinstance(node, (list, tuple)):
        for i, v in enumerate(node):
            _check_finite(v, path + (str(i),))
    elif isinstance(node, float) and not math.isfinite(node):
        raise ConfigError(f"config key '{'.'.join(path)}' = {node} is not allowed: "
                          f"numbers must be finite")


def plan(config):
    """The :class:`Plan` of a config already validated (and defaulted) by its schema: every
    scene built and validated, and refused when it would not fit in this machine's memory."""
    _check_finite(config)
    base = _scene("base", config.get("base", {}))
    _check_names("run", config["run"], config["scenes"])
    _check_names("run_sweeps", config["run_sweeps"], config["sweeps"])
    p = Plan(base)
    for name, entry in config["scenes"].items():
        p.scenes[name] = _scene(f"scenes.{name}.scene", {**entry["scene"], "name": name}, base)
        p.outputs[name] = entry["outputs"]
    for sweep in config["run_sweeps"]:
        spec = config["sweeps"][sweep]
        _scene(f"sweeps.{sweep}.scene", spec["scene"], base)
        p.sweep_cases[sweep] = []
        for case, mu, n, seed in cases(spec):
            key = f"sweeps/{sweep}/{case}"
            try:
                p.scenes[key] = case_scene(base, spec, mu, n, seed, f"{sweep}_{case}")
            except SceneError as err:
                raise ConfigError(f"config key 'sweeps.{sweep}' (case {case}): {err}") from None
            p.sweep_cases[sweep].append((key, mu, n, seed))
    for key, scene in p.scenes.items():
        try:
            check_memory(scene)
        except ResourceError as err:
            raise ConfigError(f"config scene '{key}': {err}") from None
    return p
