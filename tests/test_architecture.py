"""The package's shape: imports run one way between the layers, no module imports itself back
through others, and the analysis and figure stages never load the engine or numba
(docs/architecture.md, "Layers and the import rule")."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from granular.sources import (
    Import,
    imports,
    imports_top,
    module_name,
    module_paths,
    package_imports,
)

PACKAGE = Path(__file__).resolve().parents[1] / "granular"

BASE = {"sources"}
"""Base layers, below ``model``: modules that import nothing of the package, so every layer may
import them (``sources``, the import-graph walker)."""

ALLOWED = {
    "sources": set(),
    "model": set(BASE),
    "analysis": {"model"} | BASE,
    "engine": {"model", "analysis"} | BASE,
    "lammps": {"model", "analysis", "engine"} | BASE,
    "io": {"model", "analysis"} | BASE,
    "plots": {"model", "analysis", "io"} | BASE,
    "pipeline": {"model", "analysis", "engine", "lammps", "io", "plots"} | BASE,
    "studies": {"model", "analysis", "engine", "lammps", "io", "plots", "pipeline"} | BASE,
    "cli": {"model", "analysis", "engine", "lammps", "io", "plots", "pipeline", "studies"} | BASE,
}
"""Layer -> the layers it may import (its own always, and the top package for its version)."""

NUMBA_FREE = ("sources", "analysis", "io", "plots", "model", "pipeline.postprocess",
              "pipeline.figures", "pipeline.params", "pipeline.plan", "pipeline.registry",
              "pipeline.resources",
              "pipeline.logs", "lammps.deck", "lammps.dumps")
"""Modules (or whole layers) that must not reach the engine or numba, however indirectly."""


def _modules():
    return module_paths(PACKAGE)


def _imports(name, path, modules):
    """The package modules ``name`` imports (at any depth of its code), and whether it
    imports numba itself."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return package_imports(name, path, modules, tree), imports_top(path, "numba", tree)


@pytest.fixture(scope="module")
def graph():
    modules = _modules()
    edges, numba = {}, {}
    for name, path in modules.items():
        edges[name], numba[name] = _imports(name, path, modules)
    return edges, numba


def _layer(module):
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_module_belongs_to_a_layer(graph):
    edges, _ = graph
    assert {_layer(m) for m in edges} == set(ALLOWED) | {"__init__"}


def test_imports_run_one_way_between_layers(graph):
    edges, _ = graph
    wrong = sorted(f"{a} imports {b}" for a, targets in edges.items() for b in targets
                   if _layer(a) != _layer(b) and _layer(b) != "__init__"
                   and _layer(b) not in ALLOWED.get(_layer(a), set()))
    assert not wrong, wrong


def test_the_top_package_imports_nothing_of_its_own(graph):
    edges, _ = graph
    assert edges["granular"] == set()


def test_no_import_cycle(graph):
    edges, _ = graph
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = "open"
        for n in sorted(edges[m]):
            if state.get(n) == "open":
                cycles.append(stack[stack.index(n):] + [n])
            elif n not in state:
                visit(n, stack + [n])
        state[m] = "done"

    for m in sorted(edges):
        if m not in state:
            visit(m, [m])
    # a package's __init__ importing its own modules is not a cycle of two modules
    cycles = [c for c in cycles if not all(x == c[0] or x.startswith(c[0] + ".") for x in c)]
    assert not cycles, cycles


def test_only_the_engine_imports_numba(graph):
    _, numba = graph
    assert {_layer(m) for m, uses in numba.items() if uses} == {"engine"}


def test_analysis_and_figure_code_never_reaches_the_engine(graph):
    edges, numba = graph

    def reach(m, seen):
        for n in edges[m]:
            if n not in seen:
                seen.add(n)
                reach(n, seen)
        return seen

    for m in edges:
        if any(m == f"granular.{x}" or m.startswith(f"granular.{x}.") for x in NUMBA_FREE):
            bad = sorted(n for n in reach(m, set()) if _layer(n) == "engine" or numba[n])
            assert not bad, f"{m} reaches {bad}"


SCRIPTS = Path(__file__).resolve().parents[1] / "workflow" / "scripts"
LOADED = ("import sys\n{imports}\n"
          "print(sorted({{m.split('.')[0] for m in sys.modules}} & {{'numba', 'matplotlib'}})"
          " + sorted(m for m in sys.modules if m == 'granular.engine.engine'))\n")


def test_a_rule_script_loads_numba_only_to_simulate_and_matplotlib_only_to_draw():
    """What each stage's rule script imports before it runs, in a fresh interpreter of its
    own: numba and the engine's kernels only where the stage simulates, matplotlib only where
    it writes a figure, so that a job that does little starts in little time
    (benchmarks/README.md, "Start-up")."""
    from granular.pipeline.registry import STAGES

    jobs = {}
    for stage in STAGES.values():
        if stage.scope == "cli":
            continue
        lines = (SCRIPTS / stage.script).read_text().splitlines()
        code = LOADED.format(imports="\n".join(
            line for line in lines if line.startswith(("import ", "from "))))
        jobs[stage.key] = subprocess.Popen([sys.executable, "-c", code], text=True,
                                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert len(jobs) > 15
    for key, job in jobs.items():
        out, err = job.communicate()
        assert job.returncode == 0, err
        loaded = set(ast.literal_eval(out.strip()))
        stage = STAGES[key]
        allowed = ({"numba", "granular.engine.engine"} if stage.simulates else set()) | (
            {"matplotlib"} if any(p.endswith(".png") for p in stage.outputs.values()) else set())
        assert loaded <= allowed, f"{key}: {sorted(loaded - allowed)}"


def test_the_walker_resolves_relative_imports_and_names_submodules(tmp_path):
    """granular.sources, on a package of its own: ``from .. import x`` in a package's
    ``__init__`` and in a module, aliases, imports inside functions, and
    ``import a.b`` binding ``a``."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "top.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from . import leaf\nfrom .. import top as t\n")
    (pkg / "sub" / "leaf.py").write_text(
        "import numba.core\nimport pkg.top\n"
        "def f():\n    from ..top import g\n    from .leaf import h\n")
    modules = module_paths(pkg)
    assert set(modules) == {"pkg", "pkg.top", "pkg.sub", "pkg.sub.leaf"}
    init, leaf = modules["pkg.sub"], modules["pkg.sub.leaf"]
    assert imports("pkg.sub", init) == [Import("pkg.sub", "leaf", "leaf"),
                                        Import("pkg", "top", "t")]
    assert imports("pkg.sub.leaf", leaf) == [Import("numba.core", None, "numba"),
                                             Import("pkg.top", None, "pkg"),
                                             Import("pkg.top", "g", "g"),
                                             Import("pkg.sub.leaf", "h", "h")]
    assert package_imports("pkg.sub", init, modules) == {"pkg", "pkg.top", "pkg.sub.leaf"}
    assert package_imports("pkg.sub.leaf", leaf, modules) == {"pkg.top"}
    assert imports_top(leaf, "numba") and not imports_top(init, "numba")


def _named(doc, package, name):
    """Whether the docstring ``doc`` of the package ``package`` (dotted) names its module or
    subpackage ``name``: by its dotted name, whole (``granular.model.scene``) or relative in
    :mod: (```.scene```), or by its file name (``scene.py``; a subpackage ``scene/``)."""
    patterns = (rf"(?<![\w.]){re.escape(f'{package}.{name}')}(?![\w])", rf"`\.{name}`",
                rf"(?<![\w.]){name}\.py(?![\w])", rf"(?<![\w.]){name}/")
    return any(re.search(p, doc) for p in patterns)


def _packages():
    return sorted(p.parent for p in PACKAGE.rglob("__init__.py"))


@pytest.mark.parametrize("folder", _packages(), ids=lambda p: ".".join(p.relative_to(
    PACKAGE.parent).parts))
def test_every_package_docstring_names_its_modules(folder):
    """A package's ``__init__.py`` docstring names each of its modules and subpackages, so
    that it stays a true map of the package. Named means: by the dotted name, whole
    (``granular.model.scene``) or relative as :mod: writes it (```.scene```), or by the
    file name (``scene.py``; a subpackage ``scene/``); see :func:`_named`."""
    package = module_name(folder / "__init__.py", PACKAGE)
    doc = ast.get_docstring(ast.parse((folder / "__init__.py").read_text(encoding="utf-8")))
    members = sorted([p.stem for p in folder.glob("*.py") if p.name != "__init__.py"]
                     + [d.name for d in folder.iterdir() if (d / "__init__.py").is_file()])
    missing = [m for m in members if not _named(doc or "", package, m)]
    assert not missing, f"{package}'s docstring does not name {missing}"
