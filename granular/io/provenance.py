"""Which code made a dataset: a fingerprint of exactly the sources a stage's result depends on,
and the git commit of the checkout the package runs from.

A stage's code is named by its entry points, ``"module:function"`` strings such as
``"granular.pipeline.simulation:run_settle"`` (the table is
:data:`granular.pipeline.params.STAGE_CODE`). :func:`fingerprint` follows, in the package's
sources (read, never imported), every module-level function, class and constant an entry
refers to, in its own module and through the names it imports from other modules of the
package, and so on: the stage's code at the granularity of top-level definitions. So a
change to ``analysis.stress.particle_moments`` changes the fingerprints of compaction,
spheres, field, tables and the figures drawn from them, but not that of settling (which
never calls it); a change to one figure's function changes that figure's fingerprint only.
Each definition is hashed by its syntax tree with docstrings left out: comments,
docstrings and formatting change no fingerprint. Names from outside the package (numpy,
numba, xarray) are not followed: their versions are the environment's. Nor are the
definitions of a module that declares ``FINGERPRINTED = False``: the stage registry
(:mod:`granular.pipeline.registry`) is a table of every stage, so following it would tie each
stage's fingerprint to all the others' entries; what a stage takes from it, its entry points
and the scene sections of its parameters, is in the fingerprint and in the parameters anyway.

A fingerprint is 16 hex digits. Parsing the package takes seconds, so the fingerprints of a
source tree are kept on disk, keyed by a digest of every source's content
(:class:`granular.sources.DigestStore`): the workflow's own process computes them, and its
jobs read them. :func:`commit` is the checkout's commit (``+dirty`` when tracked files
differ from it), or None when the package does not run from a git checkout.
"""

import ast
import hashlib
import subprocess
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

from ..sources import DigestStore, digest, imports, module_paths, signature

PACKAGE = Path(__file__).resolve().parents[1]
"""The package folder whose sources are fingerprinted (``granular/``)."""


class Code(NamedTuple):
    """The code of a stage: its name (``key``, e.g. ``"settle"`` or ``"figure:reactions"``),
    the :func:`fingerprint` of its entry points and the checkout's :func:`commit` (None
    outside a checkout). Files record them as ``granular_code_of``, ``granular_code`` and
    ``granular_commit``."""
    key: str
    fingerprint: str
    commit: object


def code(key, entries, root=PACKAGE, sources=None):
    """The :class:`Code` named ``key`` of the entry points ``entries`` (``sources``: the
    tree's :func:`granular.sources.signature`, when the caller took it already)."""
    return Code(key, fingerprint(*entries, root=root, sources=sources), commit(root))


class _Module:
    """A module's top-level definitions (name -> syntax nodes) and its imports (local name
    -> ``(module, attribute or None)``), from its source."""

    def __init__(self, name, path, modules):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        self.name = name
        self.defs = {}
        self.imports = {}
        self.hashes = {}         # name -> digest of its definitions (filled when first asked)
        self.refs = {}           # name -> the units its definitions refer to (likewise)
        self.fingerprinted = True
        for node in tree.body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                self.defs.setdefault(node.name, []).append(node)
            elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                for t in targets:
                    for n in ast.walk(t):
                        if isinstance(n, ast.Name):
                            self.defs.setdefault(n.id, []).append(node)
                if (any(isinstance(t, ast.Name) and t.id == "FINGERPRINTED" for t in targets)
                        and isinstance(node.value, ast.Constant) and node.value.value is False):
                    self.fingerprinted = False
        for i in imports(name, path, tree):      # imports anywhere, functions' own included
            if i.module.split(".")[0] != PACKAGE.name:
                continue
            sub = f"{i.module}.{i.name}"
            # `import granular.x`: a module; `from . import stress` names a module;
            # `from .stress import eq1` a definition
            self.imports[i.bound] = ((i.module, None) if i.name is None
                                     else (sub, None) if sub in modules else (i.module, i.name))


def _modules(root, sources=None):
    """``{module name: _Module}`` of every module under the package folder ``root``
    (``sources``: its signature, when the caller took it)."""
    return _parsed(str(root), sources or signature(root))


@lru_cache(maxsize=8)
def _parsed(root, signature):
    paths = module_paths(root)
    return {name: _Module(name, path, paths) for name, path in paths.items()}


def _strip_docstrings(node):
    """A copy of ``node`` without the docstrings of its functions, classes and module."""
    node = ast.parse(ast.unparse(node))
    for n in ast.walk(node):
        body = getattr(n, "body", None)
        if (isinstance(n, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
                and body and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            n.body = body[1:] or [ast.Pass()]
    return node


def _references(nodes, module, modules):
    """The ``(module, name)`` units the syntax ``nodes`` of ``module`` refer to."""
    out = set()
    for node in nodes:
        for n in ast.walk(node):
            if isinstance(n, ast.Attribute):
                chain = []
                base = n
                while isinstance(base, ast.Attribute):
                    chain.append(base.attr)
                    base = base.value
                if isinstance(base, ast.Name) and base.id in module.imports:
                    target, attr = module.imports[base.id]
                    if attr is None:                 # mod.sub.name: follow the submodules
                        for name in reversed(chain):
                            if f"{target}.{name}" in modules:
                                target = f"{target}.{name}"
                            else:
                                out.add((target, name))
                                break
            elif isinstance(n, ast.Name):
                if n.id in module.defs:
                    out.add((module.name, n.id))
                elif n.id in module.imports:
                    target, attr = module.imports[n.id]
                    if attr is not None:
                        out.add((target, attr))
    return out


def units(*entries, root=PACKAGE, sources=None):
    """The definitions the entry points depend on: sorted ``(module, name)`` pairs
    (``sources``: the tree's signature, when the caller took it)."""
    modules = _modules(root, sources)
    todo, seen = [], set()
    for entry in entries:
        module, _, name = entry.partition(":")
        if module not in modules or name not in modules[module].defs:
            raise KeyError(f"no definition {entry!r} in the sources of {root}")
        todo.append((module, name))
    while todo:
        unit = todo.pop()
        if unit in seen:
            continue
        seen.add(unit)
        module = modules.get(unit[0])
        if module is None or unit[1] not in module.defs or not module.fingerprinted:
            continue                         # a re-exported or dynamic name: nothing to hash
        if unit[1] not in module.refs:       # every stage's closure walks the same units
            module.refs[unit[1]] = _references(module.defs[unit[1]], module, modules)
        todo.extend(module.refs[unit[1]] - seen)
    return sorted(u for u in seen if u[0] in modules and u[1] in modules[u[0]].defs
                  and modules[u[0]].fingerprinted)


def fingerprint(*entries, root=PACKAGE, sources=None):
    """16 hex digits of the SHA-256 of the definitions the entry points depend on
    (:func:`units`), each by its syntax tree without docstrings. ``sources``: the tree's
    :func:`granular.sources.signature` when the caller has it (a plan takes it once for
    all its stages, instead of a walk of the tree for each)."""
    return _fingerprint(entries, str(root), sources or signature(root))


@lru_cache(maxsize=256)
def _fingerprint(entries, root, signature):
    store = DigestStore(root, "fingerprints", digest(root, signature))
    key = " ".join(entries)
    found = store.get(key)
    if found is None:
        found = store.put(key, _computed(entries, root, signature))
    return found


def _computed(entries, root, signature):
    modules = _modules(root, signature)
    h = hashlib.sha256()
    for module, name in units(*entries, root=Path(root), sources=signature):
        h.update(f"{module}:{name}\n".encode())
        h.update(_unit_hash(modules[module], name))
    return h.hexdigest()[:16]


def _unit_hash(module, name):
    if name not in module.hashes:
        h = hashlib.sha256()
        for node in module.defs[name]:
            h.update(ast.dump(_strip_docstrings(node)).encode())
        module.hashes[name] = h.digest()
    return module.hashes[name]


@lru_cache(maxsize=1)
def commit(root=PACKAGE):
    """The git commit the package's checkout is at, ``+dirty`` when tracked files have
    changes; None outside a git checkout (an installed wheel) or without git."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                              text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=root, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip()[:12] + ("+dirty" if dirty.stdout.strip() else "")
