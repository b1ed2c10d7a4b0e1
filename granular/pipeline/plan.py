"""The workflow's run plan: every scene of a (schema-validated) config, built and checked
before any job runs, and the one folder that makes each distinct dataset.

The config's structure is validated by Snakemake against ``workflow/schemas/config.schema.yaml``
(which also fills its defaults); :func:`plan` then validates every scene mapping with
granular's scene schema and cross-checks the names, so that a wrong value anywhere stops the
workflow at once with a message naming its config key.

Equal datasets are made once. Two scenes whose stages have the same parameters (a named scene
and a sweep case of the same friction, count and seed; two sweeps sharing a case) would
make the same files: :meth:`Plan.owner` names, for each scene and file, the scene whose
folder makes it, the first of them in the order of ``run``, then the sweeps of
``run_sweeps``, then the other named scenes. Every rule reads and every target asks for the
file there, so only that folder's jobs are in the DAG.

Memory is not checked here: the machine that plans (a cluster's login node) need not be the
one that runs. A job checks its own scene against its own memory when it starts
(:func:`granular.model.memory.check_memory`); here the estimate only sizes the job's request
(:mod:`granular.pipeline.resources`).
"""

import json
import math
from dataclasses import dataclass, field

from ..model.scene import Scene, SceneError
from ..model.sweep import case_scene, cases
from .params import parameters

CHAIN = ("initial", "settled", "compaction")
"""The files of the simulation stages, each from the one before: generate, settle, compact."""
_STAGE = {"initial": "generate", "settled": "settle", "compaction": "compact"}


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
    owners: dict = field(default_factory=dict)

    def owner(self, key, file):
        """The scene key whose folder makes ``file`` (``initial``, ``settled``,
        ``compaction``, or a file made from one of them: ``spheres``, ``field`` from
        ``source``) for scene ``key``: ``key`` itself unless an earlier scene has the same
        parameters for every stage up to that file."""
        return self.owners[file][key]

    def shared(self):
        """``[(key, file, owner)]``: the files a scene takes from another's folder."""
        return [(key, file, own) for file in CHAIN for key, own in self.owners[file].items()
                if own != key]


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
    scene built and validated, and the folder that makes each distinct dataset."""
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
    _assign_owners(p, config)
    return p


def _assign_owners(p, config):
    """Fill ``p.owners``: for each file of :data:`CHAIN` and each scene, the first scene (in
    the order of the module docstring) with the same parameters up to that file."""
    order = list(config["run"]) + [key for cases_ in p.sweep_cases.values()
                                   for key, *_ in cases_]
    order += [k for k in p.scenes if k not in order]
    first = {}
    for key in order:
        identity = ()
        for file in CHAIN:
            identity += (json.dumps(parameters(p.scenes[key], _STAGE[file]), sort_keys=True,
                                    default=str),)
            p.owners.setdefault(file, {})[key] = first.setdefault((file, identity), key)
