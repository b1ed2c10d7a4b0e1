"""The package's import graph, read from its sources (parsed, never imported): the one walker
that the kernel cache (:func:`granular.engine.cache.kernel_sources`), the code fingerprints
(:mod:`granular.io.provenance`) and the layering test (``tests/test_architecture.py``) use.

A module is named by its dotted name (``"granular.model.timestep"``; a package by its
``__init__.py``'s folder, ``"granular.model"``). :func:`imports` lists every import
statement anywhere in a module's code (functions' own included), relative imports resolved
to absolute names; :func:`package_imports` keeps the modules of the package among them.
:func:`digest` names a source tree by its content, and a :class:`DigestStore` keeps what was
derived from one tree (the code fingerprints, the kernels' source key) on disk, so that a
process reads it instead of parsing the sources again.

This module imports nothing of the package, so every layer may use it
(docs/architecture.md, "Layers and the import rule").
"""

import ast
import hashlib
import json
import os
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple, Optional


class Import(NamedTuple):
    """One name an import statement binds: ``module`` the absolute dotted name imported
    (``import module`` or ``from module import name``), ``name`` the attribute or submodule
    taken from it (None for ``import module``) and ``bound`` the local name it gets."""
    module: str
    name: Optional[str]
    bound: str


def module_name(path, root):
    """The dotted name of the module at ``path`` in the package folder ``root``."""
    parts = list(Path(path).relative_to(Path(root).parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def module_paths(root):
    """``{dotted name: path}`` of every module (``*.py``, at any depth) under the package
    folder ``root``, sorted by path."""
    return {module_name(p, root): p for p in sorted(Path(root).rglob("*.py"))}


def imports(name, path, tree=None):
    """The :class:`Import` of every import statement in the module ``name`` at ``path``
    (``tree``: its parsed source, when already at hand), in the order of ``ast.walk``.
    ``from . import x`` in ``a.b`` (or in ``a/b/__init__.py`` as ``a.b``) reads ``a`` (or
    ``a.b``) with the name ``x``; ``import a.b`` binds ``a`` (as Python does) unless aliased."""
    if tree is None:
        tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    package = name if Path(path).name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.extend(Import(a.name, None, a.asname or a.name.split(".")[0])
                         for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.extend(Import(module, a.name, a.asname or a.name) for a in node.names)
    return found


def package_imports(name, path, modules, tree=None):
    """The modules of ``modules`` (``{dotted name: path}``, as :func:`module_paths` gives)
    that the module ``name`` at ``path`` imports, itself left out: each module imported
    from, and the submodule ``m.x`` of ``from m import x`` where ``m.x`` is a module."""
    found = set()
    for i in imports(name, path, tree):
        found.add(i.module)
        if i.name is not None:
            found.add(f"{i.module}.{i.name}")      # `from . import x` names a module too
    return {m for m in found if m in modules and m != name}


def imports_top(path, top, tree=None):
    """Whether the module at ``path`` imports the top-level package ``top`` (e.g.
    ``"numba"``) by an absolute import anywhere in its code."""
    if tree is None:
        tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import) and any(a.name.split(".")[0] == top
                                                for a in node.names):
            return True
        if (isinstance(node, ast.ImportFrom) and not node.level
                and (node.module or "").split(".")[0] == top):
            return True
    return False


def signature(root):
    """``(path, mtime, size)`` of every source under ``root``: the in-process cache key that
    makes an edited source be read again."""
    return tuple((str(p), st.st_mtime_ns, st.st_size)
                 for p in sorted(Path(root).rglob("*.py")) for st in (p.stat(),))


def digest(root, sources=None):
    """16 hex digits of the SHA-256 of every source (``*.py``) under ``root``: paths and
    contents. Read once a process while the sources stay as they are (:func:`signature`,
    or ``sources``, the signature the caller took): the kernels' cache key and the code
    fingerprints both ask for it."""
    return _digest(str(root), sources or signature(root))


@lru_cache(maxsize=8)
def _digest(root, signature):
    h = hashlib.sha256()
    for p in sorted(Path(root).rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


class DigestStore:
    """A table of values derived from one source tree, on disk:
    ``<root>/__pycache__/<name>-<digest>.json`` (``digest``: :func:`digest` of ``root``).

    It is written whole to a temporary file and renamed, so a reader sees the old table or
    the new one, never half of one; two processes adding at once may drop one addition,
    which a later process derives again. Tables of other digests are removed. An unwritable
    folder only means nothing is kept."""

    def __init__(self, root, name, digest):
        self.folder = Path(root) / "__pycache__"
        self.name = name
        self.path = self.folder / f"{name}-{digest}.json"

    def _read(self):
        try:
            found = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {}
        return found if isinstance(found, dict) else {}

    def get(self, key):
        """The value kept for ``key``, or None."""
        return self._read().get(key)

    def put(self, key, value):
        """Keep ``value`` (JSON-able) for ``key``; returns ``value``."""
        table = {**self._read(), key: value}
        try:
            self.folder.mkdir(exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.folder, prefix=f".{self.name}-", suffix=".json")
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(table, f, indent=0, sort_keys=True)
            os.replace(tmp, self.path)
            for old in self.folder.glob(f"{self.name}-*.json"):
                if old != self.path:
                    old.unlink(missing_ok=True)
        except OSError:
            pass
        return value
