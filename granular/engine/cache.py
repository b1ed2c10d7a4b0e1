"""Where numba caches the compiled kernels: a folder keyed by the kernels' own sources.

numba's ``cache=True`` checks only the source file of the function it loads: a kernel in
``integrate.py`` that inlines or calls one of ``contact.py`` is loaded from the cache unchanged
after ``contact.py`` changed, with the old callee compiled into it (wrong results or a crash
when the callee's arguments changed). So unless the user chose a folder
(``NUMBA_CACHE_DIR``), the kernels are cached under
``granular/engine/__pycache__/numba-<key>``, the key a hash of :func:`kernel_sources`: the
engine modules that import numba and every module of the package they import, directly or
not (the model's time-step constants, for example). A change to one of them starts a fresh
cache (and the folders of earlier sources are removed); a change anywhere else (a figure, a
table, a study, the engine's Python side) recompiles nothing.

A first run compiles the kernels, a minute or two, once per machine (per source): the first
engine of a process calls :func:`compile_once`, which, when the folder holds no compiled
kernels of its kind yet, takes an exclusive lock, says so ("compiling the DEM kernels, first
run only"), compiles them on a tiny scene and marks the folder. Jobs started at the same
time wait on that lock and then load what the first compiled, instead of each compiling the
same kernels.

numba's cache is not safe for processes that compile at once (numba issue #4807): saving a
new overload of a kernel reads the index, takes the first free data-file number, writes the
index and then the data. Two processes saving different overloads of one kernel together
(two workflow jobs on a cold cache) take the same number, and the index can end up naming the
other overload's machine code: the next run that loads it crashes (a segmentation fault in
the first step). :func:`lock_numba_cache` makes every save and load of a cache under the
chosen folder hold a lock on a file there (``fcntl.flock``: exclusive to save, shared to
load), so saves happen one at a time and a load never sees an index entry whose data is not
yet written.

The warm-up that :func:`compile_once` runs for the engine is
:func:`granular.engine.engine._warm_up`: it builds an engine, so it lives beside the engine
(every kernel module imports this one, which therefore imports none of them).
"""

import contextlib
import functools
import hashlib
import os
import shutil
import sys
from pathlib import Path

from ..sources import DigestStore, digest, imports_top, module_paths, package_imports

ENGINE = Path(__file__).resolve().parent
PACKAGE = ENGINE.parent
PREFIX = "numba-"


def _imports(path, modules, names):
    """The modules of ``modules`` (``{dotted name: path}`` of the package) that the module at
    ``path`` imports, as paths (``names``: ``{path: dotted name}``)."""
    return {modules[m] for m in package_imports(names[path], path, modules)}


def kernel_sources(engine=None):
    """The source files the compiled kernels depend on, sorted: every module of the engine
    folder that imports numba, and the package modules those import, transitively."""
    engine = ENGINE if engine is None else Path(engine)
    package = engine.parent
    modules = module_paths(package)
    names = {path: name for name, path in modules.items()}
    todo = [p for p in sorted(engine.glob("*.py")) if imports_top(p, "numba")]
    seen = set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        todo.extend(_imports(path, modules, names) - seen)
    return sorted(seen)


def source_key(engine=None):
    """12 hex digits of the SHA-256 of :func:`kernel_sources`, names and contents."""
    engine = ENGINE if engine is None else Path(engine)
    h = hashlib.sha256()
    for path in kernel_sources(engine):
        h.update(str(path.relative_to(engine.parent)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def kept_source_key(engine=None):
    """:func:`source_key`, kept on disk for the package's sources as they are
    (:class:`granular.sources.DigestStore`): reading every source for its imports takes a
    noticeable part of a short job's start."""
    engine = ENGINE if engine is None else Path(engine)
    store = DigestStore(engine.parent, "kernel-key", digest(engine.parent))
    return store.get("source_key") or store.put("source_key", source_key(engine))


def use_source_keyed_cache(engine=None):
    """Point numba's cache at this source's folder (no change when ``NUMBA_CACHE_DIR`` is set).
    Returns the folder, or None when the user chose one or the package folder is read-only
    (numba then falls back to its own user-wide cache)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    engine = ENGINE if engine is None else Path(engine)
    root = engine / "__pycache__"
    folder = root / (PREFIX + kept_source_key(engine))
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    for old in root.glob(PREFIX + "*"):
        if old != folder:
            shutil.rmtree(old, ignore_errors=True)   # another source's kernels
    os.environ["NUMBA_CACHE_DIR"] = str(folder)      # for numba imported after this
    if "numba" in sys.modules:                      # imported before granular
        sys.modules["numba"].config.CACHE_DIR = str(folder)
    return folder


LOCK_NAME = ".granular-cache.lock"


@contextlib.contextmanager
def _flock(folder, exclusive):
    """Hold ``fcntl.flock`` on ``folder/LOCK_NAME`` (made if absent) while in the block. Where
    the file cannot be made (a read-only folder) or the file system has no locks (some
    cluster mounts), the block runs unlocked, as numba alone would run it."""
    import fcntl
    fd = None
    try:
        fd = os.open(os.path.join(folder, LOCK_NAME), os.O_RDWR | os.O_CREAT, 0o666)
        fcntl.flock(fd, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
    except OSError:
        pass
    try:
        yield
    finally:
        if fd is not None:
            os.close(fd)         # closing the descriptor releases the lock


def _locked(method, exclusive):
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        root = _lock_root(self._cache_path)
        if root is None:
            return method(self, *args, **kwargs)
        with _flock(root, exclusive):
            return method(self, *args, **kwargs)
    wrapper._granular_locked = True
    return wrapper


def _lock_root(cache_path):
    """The folder holding the lock for a numba cache at ``cache_path``: numba's cache folder
    (``NUMBA_CACHE_DIR``, granular's or the user's) when the path lies under it, else None
    (other caches are left as numba keeps them)."""
    import numba
    root = numba.config.CACHE_DIR
    if not root:
        return None
    root = os.path.abspath(root)
    path = os.path.abspath(cache_path)
    return root if os.path.commonpath([root, path]) == root else None


def lock_numba_cache():
    """Make numba's cache saves and loads under its cache folder hold the folder's lock
    (exclusive to save, shared to load); once per process, before any kernel is loaded.
    Without ``fcntl`` (not POSIX) numba is left as it is. Returns whether the lock is on."""
    try:
        import fcntl  # noqa: F401
    except ImportError:
        return False
    from numba.core.caching import IndexDataCacheFile as cache_file
    if not getattr(cache_file.save, "_granular_locked", False):
        cache_file.save = _locked(cache_file.save, exclusive=True)
        cache_file.load = _locked(cache_file.load, exclusive=False)
    return True


COMPILE_LOCK = ".granular-compile.lock"
"""The lock held while a process compiles the kernels (apart from the save/load lock, which
numba's saves take inside it)."""
_compiled = set()


def compile_once(kind, warm, log, folder=None):
    """Make sure the kernels of ``kind`` (a name: ``"serial"``, ``"parallel"``) are compiled
    into the cache ``folder`` (numba's, by default) once: when the folder has no mark
    ``.granular-compiled-<kind>``, hold :data:`COMPILE_LOCK`, look again (another process may
    have compiled them meanwhile), and else log "compiling the DEM kernels (<kind>), first
    run only", run ``warm()`` (which compiles and saves them), mark the folder and log the
    time it took. Returns the seconds spent compiling, 0.0 when there was nothing to do.
    Once per process and kind; without a cache folder or ``fcntl``, ``warm`` is not called
    (the kernels then compile where they are first used, as numba alone does)."""
    import time
    if kind in _compiled:
        return 0.0
    _compiled.add(kind)
    if folder is None:
        import numba
        folder = numba.config.CACHE_DIR
    if not folder or not os.path.isdir(folder):
        return 0.0
    mark = os.path.join(folder, f".granular-compiled-{kind}")
    if os.path.exists(mark):
        return 0.0
    try:
        import fcntl
        fd = os.open(os.path.join(folder, COMPILE_LOCK), os.O_RDWR | os.O_CREAT, 0o666)
    except (ImportError, OSError):
        return 0.0
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:
            pass                      # a file system without locks: compile unlocked
        if os.path.exists(mark):
            return 0.0                # compiled by a job that held the lock before us
        _say(log, f"compiling the DEM kernels ({kind}), first run only: a minute or two, "
                  "once per machine and version")
        start = time.perf_counter()
        try:
            warm()
        except Exception as exc:      # the kernels then compile where they are first used
            log.warning("compiling the DEM kernels ahead failed (%s: %s); they compile where "
                        "first used", type(exc).__name__, exc)
            return time.perf_counter() - start
        took = time.perf_counter() - start
        with open(mark, "w", encoding="utf-8") as fh:
            fh.write(f"{took:.1f} s\n")
        _say(log, f"compiled the DEM kernels ({kind}) in {took:.0f} s")
        return took
    finally:
        os.close(fd)


def _say(log, message):
    """``message`` to the log and, where the log is a file (a workflow job's), to the
    terminal too."""
    log.info(message)
    if sys.stderr is not sys.__stderr__ and sys.__stderr__ is not None:
        print(message, file=sys.__stderr__, flush=True)
