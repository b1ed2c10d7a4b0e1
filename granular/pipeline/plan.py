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
the variant's overrides (``studies/sensitivity/{variant}/{scene}/s{seed}``); the engines
study (``studies.engines``), per engine, scene and seed, a velocity-Verlet member
(``studies/engines/{engine}/{scene}/s{seed}``); the box fit (``studies.box_fit``), per box
other than the scenes' own, scene and seed, a member in that box
(``studies/box_fit/{box}/{scene}/s{seed}``, ``{box}`` its sides ``LxxLy``).

Memory is not checked here: the machine that plans (a cluster's login node) need not be the
one that runs. A job checks its own scene against its own memory when it starts
(:func:`granular.model.memory.check_memory`); here the estimate only sizes the job's request
(:mod:`granular.pipeline.resources`).
"""

import glob
import json
import math
import re
from dataclasses import dataclass, field, replace

from ..io.provenance import PACKAGE
from ..model.scene import Scene, SceneError
from ..model.sweep import case_scene, cases
from ..sources import signature
from .params import parameters, stage_code, trajectory
from .registry import IMPORTED_FILES, READ_STUDIES, SCENE_FILES, SIMULATION_CHAIN, STAGES

CHAIN = tuple(STAGES[k].makes for k in SIMULATION_CHAIN)
"""The files of the simulation stages, each from the one before: initial, settled,
compaction."""


class ConfigError(SceneError):
    """A config value that is not allowed; the message names its key."""


@dataclass
class Plan:
    """The scenes of a run: ``scenes`` maps a scene key (its folder below the results) to its
    Scene, ``outputs`` a named scene to what it wants, ``members`` a named scene to its
    ensemble ``{seed: key}`` (its own seed first, its key the scene's own), ``sweep_cases`` a
    sweep to its cases ``(key, friction, count, seed)``, ``table`` the scenes of the run the
    paper's table compares, ``study_scenes`` the scenes the compaction study runs,
    ``sensitivity`` the sensitivity study's (:class:`Sensitivity`, or None when it does not
    run), ``engines`` and ``box_fit`` likewise (:class:`Engines`, :class:`BoxFit`);
    ``config`` the validated config and ``figures`` the figure table
    (``workflow/data/figures.yaml``: name -> input, function, caption).

    The jobs of the run (:meth:`jobs`), their inputs (:meth:`inputs`) and ``params:``
    (:meth:`params`) follow from these and the stages of :mod:`granular.pipeline.registry`."""
    base: Scene
    config: dict = field(default_factory=dict)
    figures: dict = field(default_factory=dict)
    scenes: dict = field(default_factory=dict)
    outputs: dict = field(default_factory=dict)
    members: dict = field(default_factory=dict)
    sweep_cases: dict = field(default_factory=dict)
    table: list = field(default_factory=list)
    study_scenes: list = field(default_factory=list)
    sensitivity: object = None
    engines: object = None
    wall_share: object = None
    box_fit: object = None
    imports: dict = field(default_factory=dict)
    owners: dict = field(default_factory=dict)
    _memo: dict = field(default_factory=dict, repr=False)

    @property
    def results(self):
        return self.config["results"]

    def owner(self, key, file):
        """The scene key whose folder makes ``file`` (``initial``, ``settled``,
        ``compaction``, or a file made from one of them with the run's settings:
        ``structure`` from ``settled``, ``spheres`` and ``field`` from the state
        ``analysis.spheres.state``) for scene ``key``: ``key`` itself unless an earlier
        scene has the same parameters for every stage up to that file."""
        while file not in self.owners and file in SCENE_FILES:
            read = STAGES[SCENE_FILES[file]].reads[0]
            file = self.config["analysis"]["spheres"]["state"] if read == "state" else read
        return self.owners[file][self.scene_key(key)]

    def scene_key(self, key):
        """``key``, refused with a :class:`ConfigError` naming it when the run has no such
        scene (a target outside the config)."""
        if key not in self.scenes:
            named = sorted(k for k in self.scenes if "/" not in k)
            tops = sorted({k.split("/")[0] + "/" for k in self.scenes if "/" in k})
            raise ConfigError(f"no scene {key!r} in this run's config: its scenes are "
                              f"{', '.join(named)} and {len(self.scenes) - len(named)} more "
                              f"below {', '.join(tops)}")
        return key

    def shared(self):
        """``[(key, file, owner)]``: the files a scene takes from another's folder (an
        ``initial`` only where the scene lists it: a settle generates its particles)."""
        return [(key, file, own) for file in CHAIN for key, own in self.owners[file].items()
                if own != key and (file != "initial" or file in self.outputs.get(key, ()))]

    def path(self, stage, output=None, **wildcards):
        """The path of output ``output`` (the first when None) of a job of ``stage``."""
        outputs = STAGES[stage].outputs
        template = outputs[output] if output is not None else next(iter(outputs.values()))
        return f"{self.results}/{template.format(**wildcards)}"

    def maker(self, key, file):
        """The stage that makes scene file ``file`` of scene ``key``: the import's for a
        scene that imports its dumps (:data:`~granular.pipeline.registry.IMPORTED_FILES`)."""
        if key in self.imports and file in IMPORTED_FILES:
            return IMPORTED_FILES[file]
        return SCENE_FILES[file]

    def scene_file(self, key, file):
        """The path of scene file ``file`` of scene ``key``, in the folder that makes it."""
        return self.path(self.maker(key, file), scene=self.owner(key, file))

    def import_pattern(self):
        """The ``{scene}`` constraint of the import rules: the scenes that import."""
        return "|".join(re.escape(k) for k in sorted(self.imports)) or "NONE"

    def setting(self, dotted):
        """The config value at the dotted key ``dotted`` (``studies.analytic.repeat``)."""
        node = self.config
        for part in dotted.split("."):
            node = node[part]
        return node

    def enabled(self, stage):
        """Whether the config runs ``stage``'s jobs at all."""
        studies = self.config["studies"]
        on = {"study-compaction": bool(self.study_scenes),
              "study-deep-column": studies["deep_column"]["enabled"],
              "study-sensitivity": self.sensitivity is not None,
              "study-engines": self.engines is not None,
              "study-box-fit": self.box_fit is not None,
              "study-structure": studies["structure"]["enabled"] and bool(self.table),
              "study-wall-share": bool(self.wall_share and self.wall_share.scenes),
              "study-janssen-columns": studies["janssen"]["enabled"],
              "study-janssen": studies["janssen"]["enabled"],
              "paper-reference": bool(self.table), "stress-table": bool(self.table)}
        return (studies["enabled"] or not stage.startswith("study-")) and on.get(stage, True)

    # -- the jobs, their inputs and params --------------------------------------------------

    def jobs(self):
        """Every job of the run, ``[(stage, wildcards)]`` in the order of the data flow,
        each once: the scenes' requested outputs and what they are made from, the sweeps, the
        table, the studies and the catalog."""
        if "jobs" in self._memo:
            return self._memo["jobs"]
        makers = {self.scene_file(key, file): (self.maker(key, file), self.owner(key, file))
                  for key in self.scenes for file in SCENE_FILES}
        found = {}

        def add(stage, **wildcards):
            job = (stage, tuple(sorted(wildcards.items())))
            if job not in found:
                found[job] = None
                for path in _flat(self.inputs(stage, **wildcards)):
                    if path in makers:               # a scene file: the job that makes it
                        add(makers[path][0], scene=makers[path][1])

        for name in self.config["run"]:
            for what in self.outputs[name]:
                if what == "figures":
                    for f, row in self.figures.items():
                        add("figure", scene=self.owner(name, row["input"]), figure=f)
                elif what == "vtp":
                    add("vtp", scene=self.owner(name, "compaction"))
                else:
                    add(self.maker(name, what), scene=self.owner(name, what))
        for stage in STAGES.values():
            if stage.scope in ("scene", "figure", "cli") or not self.enabled(stage.key):
                continue
            if stage.scope == "sweep":
                for sweep in self.sweep_cases:
                    add(stage.key, sweep=sweep)
            elif stage.scope == "column":
                for mu in self.config["studies"]["janssen"]["wall_friction"]:
                    add(stage.key, wall_friction=f"{mu:g}")
            elif stage.key != "catalog":
                add(stage.key)
        found[("catalog", ())] = None          # its inputs are every dataset above
        self._memo["jobs"] = [(stage, dict(wc)) for stage, wc in found]
        return self._memo["jobs"]

    def outputs_of(self, stage, **wildcards):
        """The output paths of a job of ``stage``."""
        return [self.path(stage, o, **wildcards) for o in STAGES[stage].outputs]

    def targets(self):
        """Every file of the run: the outputs of all its jobs (``rule all``)."""
        return [p for stage, wc in self.jobs() for p in self.outputs_of(stage, **wc)]

    def datasets(self):
        """Every netCDF file of the run, sorted (the catalog's inputs)."""
        return sorted({p for stage, wc in self.jobs() if stage != "catalog"
                       for p in self.outputs_of(stage, **wc) if p.endswith(".nc")})

    def continued(self, key):
        """The scene whose settling the settle job of scene ``key`` continues
        (:func:`_pair_settles`), or None."""
        return self._continuations()[0].get(key)

    def kept(self, key):
        """Whether a settle job continues scene ``key``'s settling (its job keeps its end)."""
        return key in self._continuations()[1]

    def _continuations(self):
        if "continues" not in self._memo:
            self._memo["continues"] = ({}, set())    # while jobs() finds the settles below
            settles = [wc["scene"] for stage, wc in self.jobs() if stage == "settle"]
            self._memo["continues"] = _pair_settles(self, settles)
        return self._memo["continues"]

    def inputs(self, stage, **wc):
        """The named inputs of a job of ``stage`` (``input: unpack(...)``): a path or a list
        of paths each."""
        s = STAGES[stage]
        if stage == "settle":
            before = self.continued(self.scene_key(wc["scene"]))
            return {"continues": self.scene_file(before, "settled")} if before else {}
        if s.imports:
            spec = self.imports[wc["scene"]]
            spec = spec if stage == "import-state" else spec["series"]
            return {k: sorted(glob.glob(spec[k])) or [spec[k]] for k in ("atoms", "pairs")}
        if s.scope == "scene":
            key = wc["scene"]
            names = {"state": self.config["analysis"]["spheres"]["state"]}
            reads = {"final" if r == "compaction" and stage == "vtp" else r: names.get(r, r)
                     for r in s.reads}
            return {n: self.scene_file(key, f) for n, f in reads.items()}
        if stage == "figure":
            return {"data": self.scene_file(wc["scene"], self.figures[wc["figure"]]["input"])}
        return _INPUTS.get(stage, lambda plan, **_: {})(self, **wc)

    def params(self, stage, **wc):
        """The ``params:`` of a job of ``stage``: ``code`` (the fingerprint of its code, a
        change of which reruns it), the scene sections it depends on with the scene's
        ``name`` (stages that build a scene), its config ``settings`` and what the plan
        derives for it."""
        memo = (stage, tuple(sorted(wc.items())))
        if memo not in self._memo:
            s = STAGES[stage]
            out = {"code": self.code(stage if stage != "figure" else
                                     "figure:" + self.figures[wc["figure"]]["function"])}
            if s.sections:
                scene = self.scenes[self.scene_key(wc["scene"])]
                out.update(scene=parameters(scene, stage), name=scene.name)
            out.update({k: self.setting(v) for k, v in s.settings.items()})
            if stage in _DERIVED:
                out.update(_DERIVED[stage][1](self, **wc))
            self._memo[memo] = out
        return self._memo[memo]

    def scene_pattern(self):
        """The ``{scene}`` wildcard's constraint: a path below one of the scenes' top folders
        (``paper_mu0``, ``ensembles``, ``sweeps``, ...). Listing every scene instead makes
        regular expressions that Snakemake compiles hundreds of times, a third of a dry
        run; the input functions refuse a scene the plan does not have."""
        own = sorted({re.escape(k) for k in self.scenes if "/" not in k})
        deep = sorted({re.escape(k.split("/")[0]) for k in self.scenes if "/" in k})
        # a top folder that is no scene itself (studies/) holds scenes only below it
        parts = ([f"(?:{'|'.join(own)})(?:/[^/]+)*"] if own else []) + (
            [f"(?:{'|'.join(deep)})(?:/[^/]+)+"] if deep else [])
        return "|".join(parts) if parts else "NONE"

    def code(self, key):
        """The code fingerprint of stage ``key`` (``figure:<function>`` for a figure), once a
        plan: the sources do not change while a workflow is planned, so their signature is
        taken once for all the stages."""
        memo = ("code", key)
        if memo not in self._memo:
            if "sources" not in self._memo:
                self._memo["sources"] = signature(PACKAGE)
            self._memo[memo] = stage_code(key, self._memo["sources"]).fingerprint
        return self._memo[memo]

    def param_names(self, stage):
        """The names of :meth:`params` of ``stage``: the same for every job of it."""
        s = STAGES[stage]
        names = ["code"] + (["scene", "name"] if s.sections else []) + list(s.settings)
        return names + list(_DERIVED.get(stage, ((), None))[0])


@dataclass
class Sensitivity:
    """The sensitivity study's runs: ``scenes`` (named scenes), ``seeds`` (how many of the
    first seeds of their ensembles each variant runs), ``variants`` (name -> its scene
    overrides), ``radii`` (representative-sphere radii, m) and ``members`` (variant -> scene ->
    ``{seed: key}``)."""
    scenes: list
    seeds: int
    variants: dict
    radii: list
    members: dict = field(default_factory=dict)


@dataclass
class Engines:
    """The engines study's runs: ``members`` (engine label -> scene -> ``{seed: key}``) of
    each table scene's first ``seeds`` seeds, on this project's engine (``granular``) and on
    LAMMPS with each rank count (``lammps``: one rank; ``lammps-<K>ranks``), all velocity
    Verlet at ``dt`` (s)."""
    scenes: list
    seeds: int
    dt: float
    members: dict = field(default_factory=dict)


@dataclass
class WallShare:
    """The wall-share study's runs: ``scenes`` (the frictional named scenes), ``seeds`` (the
    first seeds of their ensembles each variant runs), ``variants`` (label -> its
    ``contact.tangential``) and ``members`` (label -> scene -> ``{seed: key}``), the label
    :data:`WALL_SHARE_REFERENCE` the scenes' own members (this project's law)."""
    scenes: list
    seeds: int
    variants: dict
    members: dict = field(default_factory=dict)


WALL_SHARE_REFERENCE = "granular"
"""The wall-share study's label of the scenes' own law, which the variants are compared with."""


@dataclass
class BoxFit:
    """The box fit's runs: ``members`` (box label -> scene -> ``{seed: key}``) of each scene's
    first ``seeds`` seeds in each box of ``boxes`` (label -> ``(Lx, Ly)``, m), today's box
    ``today`` (the scenes' own: their whole ensembles) first; ``references`` (scene -> the
    paper's case) and the ``quantities`` fitted."""
    scenes: list
    seeds: int
    today: str
    boxes: dict
    references: dict
    quantities: list
    members: dict = field(default_factory=dict)


def box_label(lx, ly):
    """The box fit's name of a box of sides ``lx`` x ``ly`` (m): ``0.7x0.6``."""
    return f"{lx:g}x{ly:g}"


def engine_label(ranks):
    """The engines study's name of LAMMPS on ``ranks`` MPI ranks."""
    return "lammps" if ranks == 1 else f"lammps-{ranks}ranks"


def member_key(name, seed):
    """The folder of the member ``seed`` of scene ``name``'s ensemble (not its own seed's)."""
    return f"ensembles/{name}/s{seed}"


_IMPORT_NEEDS = {"initial": None, "settled": "import-state", "spheres": "import-state",
                 "field": "import-state", "compaction": "import-series", "vtp": "import-series"}
"""A scene output -> the import it needs (None: no import makes it)."""


def _imported(p, name, entry):
    """Record scene ``name``'s import (``scenes.<name>.import``), refusing what it cannot
    make: an ensemble, an initial state, and the compaction's outputs without a series."""
    spec = entry["import"]
    where = f"scenes.{name}.import"
    if entry["seeds"] != 1:
        raise ConfigError(f"config key 'scenes.{name}.seeds' = {entry['seeds']} is not allowed "
                          "for a scene that imports its dumps: it is one run, seeds: 1")
    made = {"import-state"} | ({"import-series"} if spec.get("series") else set())
    wanted = {w: _IMPORT_NEEDS.get(w) for w in entry["outputs"] if w != "figures"}
    if "figures" in entry["outputs"]:
        wanted.update({f"figures ({f})": IMPORTED_FILES.get(row["input"], "import-state")
                       for f, row in p.figures.items()})
    for what, need in wanted.items():
        if need not in made:
            raise ConfigError(
                f"config key 'scenes.{name}.outputs': {what} is not allowed: " +
                ("an imported scene has no initial state" if need is None else
                 f"it needs the compaction, which '{where}.series' (a series of dumps) "
                 "gives"))
    for spec_ in [spec] + ([spec["series"]] if spec.get("series") else []):
        for k in ("atoms", "pairs"):
            if not glob.glob(spec_[k]):
                raise ConfigError(f"config key '{where}': {k} = {spec_[k]!r} matches no file")
    p.imports[name] = spec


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


def _variant_members(p, study, label, name, varied, seeds, tag=None):
    """Add to ``p.scenes`` the members of ``varied`` (variant ``label`` of scene ``name`` in
    ``studies.<study>``) for ``seeds``, each ``studies/<study>/<label>/<name>/s<seed>`` and
    named ``<name>_<tag>_s<seed>`` (``tag`` defaults to ``label``); returns ``{seed: key}``."""
    out = {}
    for seed in seeds:
        key = f"studies/{study}/{label}/{name}/s{seed}"
        p.scenes[key] = _reseeded(varied, seed, f"{name}_{tag or label}_s{seed}")
        out[seed] = key
    return out


def _study_spec(p, config, study):
    """``(spec, scene names)`` of ``studies.<study>``, its ``scenes`` (null: the table's)
    checked; ``(None, None)`` when the studies or the study are off."""
    spec = config["studies"]
    if not spec["enabled"] or not spec[study]["enabled"]:
        return None, None
    spec = spec[study]
    names = spec["scenes"] if spec["scenes"] is not None else p.table
    _check_names(f"studies.{study}.scenes", names, config["scenes"])
    return spec, names


def _sensitivity(p, config):
    """The :class:`Sensitivity` of ``studies.sensitivity``, its variant scenes added to
    ``p.scenes``; None when the studies or the study are off."""
    spec, names = _study_spec(p, config, "sensitivity")
    if spec is None:
        return None
    seen = set()
    for k, v in enumerate(spec["variants"]):
        if v["name"] in seen or v["name"] == "baseline":
            raise ConfigError(f"config key 'studies.sensitivity.variants[{k}].name' = "
                              f"{v['name']!r} is not allowed: variant names must be unique "
                              f"and not 'baseline'")
        seen.add(v["name"])
    study = Sensitivity(list(names), spec["seeds"],
                        {v["name"]: v["scene"] for v in spec["variants"]},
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
            study.members[v][name] = _variant_members(p, "sensitivity", v, name, varied, seeds)
    return study


def _engines(p, config):
    """The :class:`Engines` of ``studies.engines``, its member scenes added to ``p.scenes``;
    None when the studies or the study are off."""
    spec, names = _study_spec(p, config, "engines")
    if spec is None:
        return None
    study = Engines(list(names), spec["seeds"], float(spec["dt"]))
    verlet = {"integrator": {"scheme": "verlet", "dt": study.dt}}
    runs = {"granular": verlet}
    for k in spec["ranks"]:
        runs[engine_label(k)] = {**verlet, "engine": {"name": "lammps", "ranks": k}}
    for label, overrides in runs.items():
        study.members[label] = {}
        for name in names:
            first = p.scenes[name].particles.seed
            varied = _scene(f"studies.engines ({label})", overrides, p.scenes[name])
            study.members[label][name] = _variant_members(
                p, "engines", label, name, varied, range(first, first + study.seeds))
    return study


def _wall_share(p, config):
    """The :class:`WallShare` of ``studies.wall_share``, its variant scenes added to
    ``p.scenes``; None when the studies or the study are off, or no scene has friction."""
    spec, names = _study_spec(p, config, "wall_share")
    if spec is None:
        return None
    if spec["scenes"] is None:
        names = [n for n in names if p.scenes[n].frictional]
    if WALL_SHARE_REFERENCE in spec["variants"]:
        raise ConfigError(f"config key 'studies.wall_share.variants.{WALL_SHARE_REFERENCE}' "
                          f"is not allowed: the name {WALL_SHARE_REFERENCE!r} is the scenes' "
                          "own members, which every variant is compared with")
    study = WallShare(list(names), spec["seeds"], dict(spec["variants"]))
    study.members[WALL_SHARE_REFERENCE] = {}
    for name in names:
        have = len(p.members[name])
        if have < spec["seeds"]:
            raise ConfigError(
                f"config key 'studies.wall_share.seeds' = {spec['seeds']} is not allowed "
                f"with scenes.{name}.seeds = {have}: the variants run the first seeds of "
                "the scene's ensemble, which is their reference")
        study.members[WALL_SHARE_REFERENCE][name] = dict(
            list(p.members[name].items())[:spec["seeds"]])
    for v, law in study.variants.items():
        study.members[v] = {}
        for name in names:
            varied = _scene(f"studies.wall_share.variants.{v}",
                            {"contact": {"tangential": law}}, p.scenes[name])
            study.members[v][name] = _variant_members(
                p, "wall_share", v, name, varied, study.members[WALL_SHARE_REFERENCE][name])
    return study


def _box_fit(p, config):
    """The :class:`BoxFit` of ``studies.box_fit``, its members added to ``p.scenes``; None when
    the studies or the study are off. Refuses scenes without the paper's case or of another
    box than the first's, a box listed twice or equal to theirs, and boxes that do not vary
    both the area and the aspect (the fit needs both)."""
    spec, names = _study_spec(p, config, "box_fit")
    if spec is None:
        return None
    key = "studies.box_fit"
    for name in names:
        if not config["scenes"][name]["reference"]:
            raise ConfigError(f"config key '{key}.scenes': {name!r} is not allowed: it has no "
                              f"'reference' (the paper's case), so nothing to fit")
    own = {name: p.scenes[name].box for name in names}
    first = own[names[0]]
    for name, box in own.items():
        if (box.lower, box.upper) != (first.lower, first.upper):
            raise ConfigError(f"config key '{key}.scenes': {name!r} is not allowed with "
                              f"{names[0]!r}: the fit finds one box for its scenes, which "
                              f"must share today's box (theirs differ)")
    (x0, y0, _), (x1, y1, z1) = first.lower, first.upper
    if None in (x0, y0, x1, y1):
        raise ConfigError(f"config key '{key}.scenes': the scenes' box is open along x or y; "
                          "the fit needs a closed footprint")
    today = box_label(x1 - x0, y1 - y0)
    boxes = {today: (x1 - x0, y1 - y0)}
    for k, (lx, ly) in enumerate(spec["boxes"]):
        label = box_label(lx, ly)
        if label in boxes:
            why = ("the scenes' own box, which their ensembles give" if label == today
                   else "a box listed before")
            raise ConfigError(f"config key '{key}.boxes[{k}]' = [{lx:g}, {ly:g}] is not "
                              f"allowed: it is {why}")
        boxes[label] = (lx, ly)
    logs = [(math.log(lx * ly), math.log(lx / ly)) for lx, ly in boxes.values()]
    spans = [max(v) - min(v) for v in zip(*logs)]
    if min(spans) < BOX_SPAN or _collinear(logs):
        raise ConfigError(f"config key '{key}.boxes' = {spec['boxes']} is not allowed: with "
                          f"today's box {today} they must vary both the area and the aspect, "
                          f"each by {100 * BOX_SPAN:g} % or more, in three boxes not on one "
                          "line of ln area against ln aspect")
    if len(names) * len(spec["quantities"]) < 3:
        raise ConfigError(f"config key '{key}.quantities' = {spec['quantities']} is not "
                          f"allowed with {len(names)} scene(s): the fit of two numbers needs "
                          "at least three observables")
    study = BoxFit(list(names), spec["seeds"], today, boxes,
                   {n: config["scenes"][n]["reference"] for n in names},
                   list(spec["quantities"]))
    study.members[today] = {n: dict(p.members[n]) for n in names}
    for k, (label, (lx, ly)) in enumerate(list(boxes.items())[1:]):
        study.members[label] = {}
        for name in names:
            varied = _scene(f"{key}.boxes[{k}]", {"box": {"upper": [x0 + lx, y0 + ly, z1]}},
                            p.scenes[name])
            seed0 = p.scenes[name].particles.seed
            study.members[label][name] = _variant_members(
                p, "box_fit", label, name, varied, range(seed0, seed0 + study.seeds),
                tag=f"box{label}")
    return study


BOX_SPAN = 0.01
"""The least span of the box fit's grid in ln area and in ln aspect (1 %)."""


def _collinear(points):
    """Whether the points ``(u, v)`` lie on one line (to within 1e-3 of their spread)."""
    (u0, v0), rest = points[0], points[1:]
    far = max(rest, key=lambda q: math.hypot(q[0] - u0, q[1] - v0))
    d = math.hypot(far[0] - u0, far[1] - v0)
    return all(abs((u - u0) * (far[1] - v0) - (v - v0) * (far[0] - u0)) <= 1e-3 * d * d
               for u, v in rest)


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


_COUNTS = {"seeds", "seed", "count", "repeat"}
"""Config keys that count (an integer, or a list of them)."""


def _check_finite(node, path=()):
    """JSON schema lets NaN and inf through its range checks, and 1.0 through "integer":
    refuse them anywhere."""
    if isinstance(node, dict):
        for k, v in node.items():
            _check_finite(v, path + (str(k),))
    elif isinstance(node, (list, tuple)):
        for i, v in enumerate(node):
            _check_finite(v, path + (str(i),))
    elif isinstance(node, float) and not math.isfinite(node):
        raise ConfigError(f"config key '{'.'.join(path)}' = {node} is not allowed: "
                          f"numbers must be finite")
    elif isinstance(node, float) and _COUNTS & set(path[-2:]):
        # JSON schema's "integer" takes 1.0; range() and the generator do not
        raise ConfigError(f"config key '{'.'.join(path)}' = {node} is not allowed: it counts, "
                          f"so it must be an integer (write {node:.0f}, not {node})")


def plan(config, figures=None):
    """The :class:`Plan` of a config already validated (and defaulted) by its schema
    (``workflow/schemas/config.schema.yaml``), with the figure table ``figures`` (name ->
    ``{input, function, caption}``; none when None): every scene built and validated, and the
    folder that makes each distinct dataset."""
    _check_finite(config)
    base = _scene("base", config.get("base", {}))
    _check_names("run", config["run"], config["scenes"])
    _check_names("run_sweeps", config["run_sweeps"], config["sweeps"])
    p = Plan(base, config, dict(figures or {}))
    for name, entry in config["scenes"].items():
        p.scenes[name] = _scene(f"scenes.{name}.scene", {**entry["scene"], "name": name}, base)
        p.outputs[name] = entry["outputs"]
        if entry.get("import"):
            _imported(p, name, entry)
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
    study = config["studies"]["compaction"]["scenes"]
    p.study_scenes = list(study) if study is not None else list(p.table)
    _check_names("studies.compaction.scenes", p.study_scenes, p.scenes)
    p.sensitivity = _sensitivity(p, config)
    p.engines = _engines(p, config)
    p.wall_share = _wall_share(p, config)
    p.box_fit = _box_fit(p, config)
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
        identity = (key,) if key in p.imports else ()     # an import is its own
        for file in CHAIN:
            identity += (json.dumps(parameters(p.scenes[key], SCENE_FILES[file]), sort_keys=True,
                                    default=str),)
            p.owners.setdefault(file, {})[key] = first.setdefault((file, identity), key)


def _pair_settles(p, keys):
    """``({key: earlier}, {earlier, ...})``: for each settle of ``keys`` (scenes of this
    engine that settle) the one whose settling it continues, and those continued. Two
    scenes of one :func:`~granular.pipeline.params.trajectory` follow it; a settling whose
    rule stops after another's (:meth:`granular.model.scene.Settle.stops_after`) continues
    the latest such one, so that the trajectory they share runs once. The sensitivity
    study's thresholds and its members' own settling are such a family."""
    families = {}
    for key in keys:
        sc = p.scenes[key]
        if key in p.imports or sc.engine.name == "lammps":
            continue
        alike = json.dumps(trajectory(parameters(sc, "settle")), sort_keys=True, default=str)
        families.setdefault(alike, []).append(key)
    continues = {}
    for family in families.values():
        rules = {k: p.scenes[k].settle for k in family}
        for key in family:
            before = [k for k in family if k != key and rules[key].stops_after(rules[k])]
            latest = [k for k in before
                      if not any(o != k and rules[o].stops_after(rules[k]) for o in before)]
            if latest:
                continues[key] = latest[0]
    return continues, set(continues.values())


def _flat(inputs):
    """The paths of a job's named inputs (each a path or a list of paths)."""
    for v in inputs.values():
        yield from ([v] if isinstance(v, str) else v)


# -- what the plan derives for the stages that read more than one scene ---------------------

def _compaction_cases(p):
    """Compaction-study case name (``compaction_mu{friction}``) -> scene key."""
    return {f"compaction_mu{p.scenes[n].contact.friction:g}": n for n in p.study_scenes}


def _sensitivity_runs(p):
    """The sensitivity study's runs ``[variant, scene, seed, key]``, the baseline (the scenes'
    whole ensembles) first."""
    if p.sensitivity is None:
        return []
    runs = [["baseline", n, seed, key] for n in p.sensitivity.scenes
            for seed, key in p.members[n].items()]
    return runs + [[v, n, seed, key] for v, by_scene in p.sensitivity.members.items()
                   for n, seeds in by_scene.items() for seed, key in seeds.items()]


def _engine_runs(p):
    """The engines study's runs ``[engine, scene, seed, key]``."""
    if p.engines is None:
        return []
    return [[e, n, seed, key] for e, by_scene in p.engines.members.items()
            for n, seeds in by_scene.items() for seed, key in seeds.items()]


def _wall_share_runs(p):
    """The wall-share study's runs ``[label, scene, seed, key]``, the scenes' own first."""
    if p.wall_share is None:
        return []
    return [[v, n, seed, key] for v, by_scene in p.wall_share.members.items()
            for n, seeds in by_scene.items() for seed, key in seeds.items()]


def _box_fit_runs(p):
    """The box fit's runs ``[box, scene, seed, key]``, today's box (the scenes' ensembles)
    first."""
    if p.box_fit is None:
        return []
    return [[b, n, seed, key] for b, by_scene in p.box_fit.members.items()
            for n, seeds in by_scene.items() for seed, key in seeds.items()]


def _table_files(p, file="compaction"):
    """The ``file`` of every member of the table's scenes, scene by scene, seed by seed."""
    return [p.scene_file(k, file) for n in p.table for k in p.members[n].values()]


def _read_studies(p):
    """The studies' datasets the table's reading takes, those the run makes
    (:data:`granular.pipeline.registry.READ_STUDIES`): input name -> path."""
    return {name: p.path(stage, "nc") for name, stage in READ_STUDIES.items()
            if p.enabled(stage)}


def _error_inputs(p):
    out = {"rows": [p.path("study-analytic")]}
    if p.study_scenes:
        out["rows"].append(p.path("study-compaction"))
        if p.table:
            out["ensemble"] = p.path("stress-table", "nc")
    return out


_INPUTS = {
    "sweep-summary": lambda p, sweep: {
        "compaction": [p.scene_file(k, "compaction") for k, *_ in p.sweep_cases[sweep]]},
    "sweep-figures": lambda p, sweep: {"summary": p.path("sweep-summary", sweep=sweep)},
    "stress-table": lambda p: {"compaction": _table_files(p),
                               "reference": p.path("paper-reference"), **_read_studies(p)},
    "catalog": lambda p: {"datasets": p.datasets()},
    "study-compaction": lambda p: {
        "settled": [p.scene_file(n, "settled") for n in _compaction_cases(p).values()]},
    "study-error-vs-runtime": _error_inputs,
    "study-stability-table": lambda p: {"cases": [p.path("study-stability-cases")] + (
        [p.path("study-deep-column")] if p.enabled("study-deep-column") else [])},
    "study-sensitivity": lambda p: {
        f: [p.scene_file(key, f) for *_, key in _sensitivity_runs(p)]
        for f in ("settled", "compaction")},
    "study-engines": lambda p: {
        "compaction": [p.scene_file(key, "compaction") for *_, key in _engine_runs(p)]},
    "study-structure": lambda p: {f: _table_files(p, f) for f in ("structure", "compaction")},
    "study-wall-share": lambda p: {
        "compaction": [p.scene_file(key, "compaction") for *_, key in _wall_share_runs(p)],
        "reference": p.path("paper-reference")},
    "study-box-fit": lambda p: {
        "compaction": [p.scene_file(key, "compaction") for *_, key in _box_fit_runs(p)],
        "reference": p.path("paper-reference")},
    "study-janssen": lambda p: {"columns": [
        p.path("study-janssen-columns", wall_friction=f"{mu:g}")
        for mu in p.config["studies"]["janssen"]["wall_friction"]]},
}
"""Stage -> its named inputs, for the stages whose inputs are not one scene's files."""

_DERIVED = {
    "settle": (("keep",), lambda p, scene: {"keep": p.kept(scene)}),
    "figure": (("function", "caption"), lambda p, scene, figure: {
        k: p.figures[figure][k] for k in ("function", "caption")}),
    "sweep-summary": (("coords",), lambda p, sweep: {"coords": {
        c: [case[i] for case in p.sweep_cases[sweep]]
        for i, c in ((1, "friction"), (2, "count"), (3, "seed"))}}),
    "stress-table": (("members",), lambda p: {"members": {
        n: [p.config["scenes"][n]["reference"], list(p.members[n])] for n in p.table}}),
    "study-compaction": (("cases", "scenes", "names"), lambda p: {
        "cases": list(_compaction_cases(p)),
        "scenes": {c: parameters(p.scenes[n], "compact") for c, n in _compaction_cases(p).items()},
        "names": {c: p.scenes[n].name for c, n in _compaction_cases(p).items()}}),
    "study-error-vs-runtime": (("ensembles",), lambda p: {"ensembles": {
        c: n for c, n in _compaction_cases(p).items() if n in p.table}}),
    "study-sensitivity": (("runs", "variants", "radii", "seeds"), lambda p: {
        "runs": [run[:3] for run in _sensitivity_runs(p)],
        "variants": p.sensitivity.variants if p.sensitivity else {},
        "radii": p.sensitivity.radii if p.sensitivity else [],
        "seeds": p.sensitivity.seeds if p.sensitivity else 0}),
    "study-engines": (("runs",), lambda p: {"runs": [run[:3] for run in _engine_runs(p)]}),
    "study-wall-share": (("runs", "cases", "laws"), lambda p: {
        "runs": [run[:3] for run in _wall_share_runs(p)],
        "cases": {n: p.config["scenes"][n].get("reference") for n in
                  (p.wall_share.scenes if p.wall_share else [])},
        "laws": {v: ", ".join(f"{k}: {x}" for k, x in vars(p.scenes[key].contact.tangential)
                              .items() if x is not None)
                 for v, _, _, key in _wall_share_runs(p)}}),
    "study-structure": (("members",), lambda p: {"members": [
        [n, seed] for n in p.table for seed in p.members[n]]}),
    "study-box-fit": (("runs", "today", "references", "quantities"), lambda p: {
        "runs": [run[:3] for run in _box_fit_runs(p)],
        "today": p.box_fit.today if p.box_fit else "",
        "references": p.box_fit.references if p.box_fit else {},
        "quantities": p.box_fit.quantities if p.box_fit else []}),
    "import-state": (("kind", "dt"), lambda p, scene: {
        k: p.imports[scene].get(k) for k in ("kind", "dt")}),
    "import-series": (("kind", "dt"), lambda p, scene: {
        k: p.imports[scene].get(k) for k in ("kind", "dt")}),
}
"""Stage -> (the names of the ``params:`` the plan derives for it, the function giving them)."""
