"""The workflow's run plan: every scene of a (schema-validated) config, built and checked
before any job runs, and the one folder that makes each distinct dataset.

The config's structure is validated by Snakemake against ``workflow/schemas/config.schema.yaml``
(which also fills its defaults); :func:`plan` then validates every scene mapping with
granular's scene schema and cross-checks the names, so that a wrong value anywhere stops the
workflow at once with a message naming its config key.

Equal datasets are made once. Two scenes whose stages have the same parameters (a named scene
and a sweep case of the same friction, count and seed; two sweeps sharing a case) would
make the same files: :meth:`Plan.owner` names, for each scene and file, the scene whose
folder makes it, the first of them in the order of ``run`` (each scene followed by its
ensemble's members), then the sweeps of ``run_sweeps``, then the other scenes. Every rule
reads and every target asks for the file there, so only that folder's jobs are in the DAG.

A named scene with ``seeds: n`` is an ensemble of n realisations: its own seed (its folder)
and the next n - 1 seeds (:func:`member_key`), which differ in nothing else. The
sensitivity study (``studies.sensitivity``) adds, per variant, scene and seed, a scene with
the variant's overrides (``studies/sensitivity/{variant}/{scene}/s{seed}``).

Memory is not checked here: the machine that plans (a cluster's login node) need not be the
one that runs. A job checks its own scene against its own memory when it starts
(:func:`granular.model.memory.check_memory`); here the estimate only sizes the job's request
(:mod:`granular.pipeline.resources`).
"""

import json
import math
from dataclasses import dataclass, field, replace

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
    Scene, ``outputs`` a named scene to what it wants, ``members`` a named scene to its
    ensemble ``{seed: key}`` (its own seed first, its key the scene's own), ``sweep_cases`` a
    sweep to its cases ``(key, friction, count, seed)``, ``table`` the scenes of the run the
    paper's table compares, ``sensitivity`` the sensitivity study's (:class:`Sensitivity`,
    or None when it does not run)."""
    base: Scene
    scenes: dict = field(default_factory=dict)
    outputs: dict = field(default_factory=dict)
    members: dict = field(default_factory=dict)
    sweep_cases: dict = field(default_factory=dict)
    table: list = field(default_factory=list)
    sensitivity: object = None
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


@dataclass
class Sensitivity:
    """The sensitivity study's runs: ``scenes`` (named scenes), ``seeds`` (how many of the
    first seeds of their ensembles each variant runs), ``variants`` (name -> its scene overrides), ``radii`` (representative-
    sphere radii, m) and ``members`` (variant -> scene -> ``{seed: key}``)."""
    scenes: list
    seeds: int
    variants: dict
    radii: list
    members: dict = field(default_factory=dict)


def member_key(name, seed):
    """The folder of the member ``seed`` of scene ``name``'s ensemble (not its own seed's)."""
    return f"ensembles/{name}/s{seed}"


def _reseeded(scene, seed, name):
    """``scene`` with another generator seed and name (nothing else changes, so nothing needs
    validating again)."""
    return replace(scene, name=name, particles=replace(scene.particles, seed=seed))


def _members(p, name, scene, count):
    """Fill ``p.members[name]`` and ``p.scenes`` with the ``count`` members of ``name``: its
    own seed and the next ones."""
    first = scene.particles.seed
    p.members[name] = {first: name}
    for seed in range(first + 1, first + count):
        key = member_key(name, seed)
        p.scenes[key] = _reseeded(scene, seed, f"{name}_s{seed}")
        p.members[name][seed] = key


def _sensitivity(p, config):
    """The :class:`Sensitivity` of ``studies.sensitivity``, its variant scenes added to
    ``p.scenes``; None when the studies or the study are off."""
    spec = config["studies"]
    if not spec["enabled"] or not spec["sensitivity"]["enabled"]:
        return None
    spec = spec["sensitivity"]
    names = spec["scenes"] if spec["scenes"] is not None else p.table
    _check_names("studies.sensitivity.scenes", names, config["scenes"])
    seen = set()
    for k, v in enumerate(spec["variants"]):
        if v["name"] in seen or v["name"] == "baseline":
            raise ConfigError(f"config key 'studies.sensitivity.variants[{k}].name' = "
                              f"{v['name']!r} is not allowed: variant names must be unique "
                              f"and not 'baseline'")
        seen.add(v["name"])
    study = Sensitivity(list(names), spec["seeds"], {v["name"]: v["scene"] for v in spec["variants"]},
                        list(spec["sphere_radii"]))
    for name in names:
        have = len(p.members[name])
        if have < 2 or have < spec["seeds"]:
            raise ConfigError(
                f"config key 'studies.sensitivity.seeds' = {spec['seeds']} is not allowed "
                f"with scenes.{name}.seeds = {have}: the study compares its variants with the "
                f"scene's ensemble, which needs at least 2 seeds and at least as many as the "
                f"study runs")
    for v, overrides in study.variants.items():
        study.members[v] = {}
        for name in names:
            seeds = list(p.members[name])[:spec["seeds"]]
            varied = _scene(f"studies.sensitivity.variants ({v}).scene", overrides,
                            p.scenes[name])
            study.members[v][name] = {}
            for seed in seeds:
                key = f"studies/sensitivity/{v}/{name}/s{seed}"
                p.scenes[key] = _reseeded(varied, seed, f"{name}_{v}_s{seed}")
                study.members[v][name][seed] = key
    return study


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
        _members(p, name, p.scenes[name], entry["seeds"])
    p.table = [n for n in config["run"] if config["scenes"][n]["reference"]]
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
    p.sensitivity = _sensitivity(p, config)
    _assign_owners(p, config)
    return p


def _assign_owners(p, config):
    """Fill ``p.owners``: for each file of :data:`CHAIN` and each scene, the first scene (in
    the order of the module docstring) with the same parameters up to that file."""
    order = [key for name in config["run"] for key in p.members[name].values()]
    order += [key for cases_ in p.sweep_cases.values() for key, *_ in cases_]
    order += [k for k in p.scenes if k not in order]
    first = {}
    for key in order:
        identity = ()
        for file in CHAIN:
            identity += (json.dumps(parameters(p.scenes[key], _STAGE[file]), sort_keys=True,
                                    default=str),)
            p.owners.setdefault(file, {})[key] = first.setdefault((file, identity), key)
