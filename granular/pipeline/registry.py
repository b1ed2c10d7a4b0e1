"""The workflow's stages, each declared once: what it runs, what it reads, what it writes, whether
it simulates and what its job asks a cluster for.

Every table the workflow needs is derived from :data:`STAGES`: the code each stage's
fingerprint follows (:data:`STAGE_CODE`), the scene sections its parameters hold
(:data:`STAGE_SECTIONS`), the stages that simulate (:data:`SIMULATED_STAGES`), the rules'
``output:``, ``log:``, ``benchmark:`` and ``params:`` (``workflow/rules/common.smk``) and every
target list (:meth:`granular.pipeline.plan.Plan.jobs`). Adding a stage is a rule in
``workflow/rules/``, its script in ``workflow/scripts/`` and an entry here;
``tests/pipeline/test_registry.py`` checks that the three agree (docs/architecture.md,
"Workflow").

Paths are templates below the run's results folder, with the wildcards of the stage's
``scope``:

- ``scene``: ``{scene}``, a scene key (its folder: ``paper_mu0``, ``ensembles/paper_mu0/s2``);
- ``figure``: ``{scene}`` and ``{figure}``, a row of ``workflow/data/figures.yaml``;
- ``sweep``: ``{sweep}``, a sweep of ``run_sweeps``;
- ``column``: ``{wall_friction}``, a Janssen column's wall friction;
- ``run``: none, one job a run.
"""

from dataclasses import dataclass, field

FINGERPRINTED = False
"""No stage's code fingerprint follows this table (:mod:`granular.io.provenance`): an edit to
one stage's entry here changes no other stage's datasets."""


@dataclass(frozen=True)
class Stage:
    """One stage of the workflow.

    - ``key``: its name in the datasets (``granular_code_of``) and here; its rule is ``rule``
      (``key`` with ``-`` as ``_`` unless given) and its script ``workflow/scripts/<script>``.
    - ``entry``: its code, as ``"module:function"`` entry points (:mod:`granular.io.provenance`).
    - ``sections``: the scene sections its parameters hold (scene stages that build a scene).
    - ``makes`` / ``reads``: the scene file it writes / the scene files it reads (``initial``,
      ``settled``, ``compaction``, ``spheres``, ``field``; ``state`` is the file the analysis
      measures, ``analysis.spheres.state``), for a stage of scope ``scene`` or ``figure``.
    - ``outputs``: output name -> path template; ``report``: output name -> (caption file in
      ``workflow/report/``, report category); ``log``, ``benchmark``: path templates.
    - ``settings``: ``params:`` name -> a config key (``studies.analytic.repeat``).
    - ``simulates``: it runs the engine (numba); ``resources``: ``"simulation"`` or
      ``"analysis"``, how :func:`granular.pipeline.resources.job_resources` sizes its job from
      its scene, or None (the defaults); ``local``: it runs where Snakemake runs.
    - ``imports``: it makes its scene file from another code's dumps, for the scenes whose
      config entry has ``import`` (in place of the stage that otherwise makes that file).
    """
    key: str
    scope: str
    entry: tuple
    outputs: dict
    log: str
    benchmark: str = None
    script: str = None
    rule: str = None
    sections: tuple = ()
    makes: str = None
    reads: tuple = ()
    report: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    simulates: bool = False
    resources: str = None
    local: bool = False
    imports: bool = False

    def __post_init__(self):
        object.__setattr__(self, "rule", self.rule or self.key.replace("-", "_"))
        object.__setattr__(self, "script", self.script or f"{self.rule}.py")


_BUILD = ("particles", "material", "contact", "box", "wall_material")
_RUN = ("gravity", "integrator", "guard")
_IMPORT = ("material", "contact", "box", "wall_material", "gravity")
_SIM = "granular.pipeline.simulation"
_POST = "granular.pipeline.postprocess"
_STUDY = "granular.studies"


def _scene_stage(key, entry, makes, sections, reads=(), **kw):
    """A stage writing one file of each scene: ``{scene}/<makes>.nc``, logged and benchmarked
    under the scene's folder."""
    return Stage(key, "scene", entry, {"nc": f"{{scene}}/{makes}.nc"}, f"{{scene}}/logs/{key}.log",
                 f"{{scene}}/benchmarks/{key}.tsv", sections=sections, makes=makes,
                 reads=reads, **kw)


def _study(key, name, entry, outputs, report=None, **kw):
    """A study stage: ``studies/<name>.<ext>`` for each output, logged under ``studies/``."""
    return Stage(key, "run", entry, {e: f"studies/{p}" for e, p in outputs.items()},
                 f"studies/logs/{name}.log", f"studies/benchmarks/{name}.tsv",
                 report={e: (c, "studies") for e, c in (report or {}).items()}, **kw)


_STAGES = (
    _scene_stage("generate", (f"{_SIM}:run_generate",), "initial", _BUILD,
                 simulates=True, resources="simulation"),
    # a settle generates its scene's particles (milliseconds) rather than reading initial.nc,
    # which only a scene listing `initial` in its outputs has: a job fewer a scene; the plan
    # gives it the settled state it continues, if any (Plan.continued)
    _scene_stage("settle", (f"{_SIM}:run_settle",), "settled",
                 _BUILD + ("gravity", "integrator", "settle", "guard", "engine"),
                 simulates=True, resources="simulation"),
    _scene_stage("compact", (f"{_SIM}:run_compact",), "compaction",
                 ("material", "contact", "wall_material", "gravity", "integrator", "compact",
                  "guard", "engine"), reads=("settled",), simulates=True, resources="simulation"),
    _scene_stage("spheres", (f"{_POST}:run_spheres",), "spheres", (), reads=("state",),
                 settings={"spacing": "analysis.spheres.spacing",
                           "radius": "analysis.spheres.radius"}, resources="analysis"),
    _scene_stage("field", (f"{_POST}:run_field",), "field", (), reads=("spheres",),
                 settings={"spacing": "analysis.field.spacing"}, resources="analysis"),
    _scene_stage("structure", (f"{_STUDY}.structure.member:measure_file",), "structure", (),
                 reads=("settled",), resources="analysis"),
    Stage("vtp", "scene", ("granular.io.paraview:state_file_to_vtp",),
          {"settled": "{scene}/settled.vtp", "final": "{scene}/final.vtp"},
          "{scene}/logs/vtp.log", "{scene}/benchmarks/vtp.tsv", reads=("settled", "compaction"),
          resources="analysis"),
    Stage("figure", "figure", ("granular.pipeline.figures:run_figure",),
          {"png": "{scene}/figures/{figure}.png"}, "{scene}/logs/{figure}.log",
          "{scene}/benchmarks/{figure}.tsv", report={"png": ("figure.rst", "{scene}")},
          resources="analysis"),
    Stage("trajectory", "cli", (f"{_SIM}:run_trajectory",), {}, "",
          sections=_BUILD + _RUN, simulates=True, resources="simulation"),
    _scene_stage("import-state", ("granular.pipeline.imported:run_import",), "settled",
                 _IMPORT, imports=True, resources="analysis"),
    _scene_stage("import-series", ("granular.pipeline.imported:run_import",), "compaction",
                 _IMPORT, imports=True, resources="analysis"),
    Stage("sweep-summary", "sweep", (f"{_POST}:run_sweep_summary",),
          {"nc": "sweeps/{sweep}/summary.nc"}, "sweeps/{sweep}/logs/summary.log",
          "sweeps/{sweep}/benchmarks/summary.tsv"),
    Stage("sweep-figures", "sweep", ("granular.pipeline.figures:run_sweep_figures",),
          {f: f"sweeps/{{sweep}}/{f}.png"
           for f in ("stress_vs_N", "walls_vs_mu", "solid_fraction_vs_mu")},
          "sweeps/{sweep}/logs/figures.log", "sweeps/{sweep}/benchmarks/figures.tsv",
          report={f: ("sweep.rst", "sweep {sweep}")
                  for f in ("stress_vs_N", "walls_vs_mu", "solid_fraction_vs_mu")}),
    Stage("paper-reference", "run", (f"{_POST}:run_paper_reference",),
          {"nc": "paper_reference.nc"}, "logs/paper_reference.log", local=True),
    Stage("stress-table", "run", (f"{_POST}:run_stress_table",),
          {"nc": "tables/stress_ensemble.nc", "csv": "tables/stress_tensors.csv",
           "md": "tables/stress_tensors.md", "png": "tables/stress_tensors.png"},
          "logs/stress_table.log",
          report={"csv": ("table.rst", "tables"), "png": ("table_figure.rst", "tables")},
          local=True),
    Stage("catalog", "run", ("granular.io.catalog:write",), {"csv": "catalog.csv"},
          "logs/catalog.log", report={"csv": ("catalog.rst", "datasets")}, local=True),
    _study("study-analytic", "analytic", (f"{_STUDY}.error_vs_runtime.stages:run_analytic",),
           {"nc": "analytic.nc"}, settings={"repeat": "studies.analytic.repeat"},
           simulates=True),
    _study("study-compaction", "compaction",
           (f"{_STUDY}.error_vs_runtime.stages:run_compaction",), {"nc": "compaction_dt.nc"},
           settings={"duration": "studies.compaction.duration"}, simulates=True),
    _study("study-error-vs-runtime", "error_vs_runtime",
           (f"{_STUDY}.error_vs_runtime.stages:run_summary",),
           {"nc": "error_vs_runtime.nc", "png": "error_vs_runtime.png",
            "md": "error_vs_runtime.md"}, report={"png": "study_error_vs_runtime.rst"}),
    _study("study-stability-cases", "stability_cases", (f"{_STUDY}.stability.stages:run_suite",),
           {"nc": "stability_cases.nc"}, settings={"duration": "studies.stability.duration"},
           simulates=True),
    _study("study-deep-column", "deep_column", (f"{_STUDY}.stability.stages:run_column",),
           {"nc": "deep_column.nc"}, settings={"n_particles": "studies.deep_column.count",
                                               "duration": "studies.deep_column.duration"},
           simulates=True),
    _study("study-stability-table", "stability", (f"{_STUDY}.stability.stages:run_table",),
           {"nc": "stability.nc", "md": "stability.md"}, report={"md": "study_stability.rst"},
           rule="study_stability", script="study_stability.py"),
    _study("study-sensitivity", "sensitivity",
           (f"{_STUDY}.sensitivity.stages:run_sensitivity",),
           {"nc": "sensitivity.nc", "md": "sensitivity.md", "png": "sensitivity.png"},
           report={"png": "study_sensitivity.rst"},
           settings={"spheres": "analysis.spheres", "field": "analysis.field"}),
    _study("study-engines", "engines", (f"{_STUDY}.engines.stages:run_engines",),
           {"nc": "engines.nc", "md": "engines.md", "png": "engines.png"},
           report={"md": "study_engines.rst", "png": "study_engines.rst"}),
    _study("study-structure", "structure", (f"{_STUDY}.structure.stages:run_structure",),
           {"nc": "structure.nc", "md": "structure.md", "png": "structure.png"},
           report={"md": "study_structure.rst", "png": "study_structure.rst"}),
    _study("study-wall-share", "wall_share", (f"{_STUDY}.wall_share.stages:run_wall_share",),
           {"nc": "wall_share.nc", "md": "wall_share.md", "png": "wall_share.png"},
           report={"md": "study_wall_share.rst", "png": "study_wall_share.rst"}),
    _study("study-box-fit", "box_fit", (f"{_STUDY}.box_fit.stages:run_box_fit",),
           {"nc": "box_fit.nc", "md": "box_fit.md", "png": "box_fit.png"},
           report={"md": "study_box_fit.rst", "png": "study_box_fit.rst"}),
    Stage("study-janssen-columns", "column", (f"{_STUDY}.janssen.stages:run_columns",),
          {"nc": "studies/janssen/mu{wall_friction}.nc"},
          "studies/logs/janssen_mu{wall_friction}.log",
          "studies/benchmarks/janssen_mu{wall_friction}.tsv",
          settings={k: f"studies.janssen.{k}"
                    for k in ("side", "heights", "particle_friction", "seed", "max_time")},
          simulates=True),
    _study("study-janssen", "janssen", (f"{_STUDY}.janssen.stages:run_summary",),
           {"nc": "janssen.nc", "md": "janssen.md", "png": "janssen.png"},
           report={"md": "study_janssen.rst", "png": "study_janssen.rst"}),
)

STAGES = {s.key: s for s in _STAGES}
"""Stage key -> :class:`Stage`, in the order of the data flow."""

STAGE_CODE = {k: s.entry for k, s in STAGES.items()}
"""The code of each stage, by its entry points: what its fingerprint follows
(:mod:`granular.io.provenance`). A paper figure's is
:func:`granular.pipeline.params.figure_code`'s."""

STAGE_SECTIONS = {k: s.sections for k, s in STAGES.items() if s.sections}
"""The scene sections a stage's parameters hold (its dataset id hashes them)."""

SIMULATED_STAGES = tuple(k for k, s in STAGES.items() if s.simulates)
"""The stages that run the engine (their jobs import numba)."""

SCENE_FILES = {s.makes: k for k, s in STAGES.items() if s.makes and not s.imports}
"""Scene file (``initial``, ``settled``, ...) -> the stage that makes it."""

IMPORTED_FILES = {s.makes: k for k, s in STAGES.items() if s.imports}
"""Scene file -> the stage that makes it from dumps, for a scene that imports."""

SIMULATION_CHAIN = tuple(k for k, s in STAGES.items()
                         if s.scope == "scene" and s.resources == "simulation")
"""A scene's simulation stages in the order they run, each from the one before: generate,
settle, compact."""


READ_STUDIES = {"box_fit": "study-box-fit", "structure": "study-structure",
                "wall_share": "study-wall-share"}
"""The studies whose datasets the stress table's reading takes, where the run makes them
(:data:`granular.analysis.reading.STUDIES`) -> the stage that writes each one's dataset."""


def rule_stage(rule):
    """The :class:`Stage` of the workflow rule named ``rule``."""
    for s in STAGES.values():
        if s.rule == rule:
            return s
    raise KeyError(f"rule {rule!r} has no stage in granular.pipeline.registry.STAGES")
