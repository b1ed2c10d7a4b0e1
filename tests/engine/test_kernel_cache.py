"""The numba cache folder follows the kernels' own sources (granular.engine.cache): a change to a
kernel or to a module a kernel imports starts a fresh cache; a change anywhere else compiles
nothing anew."""

import os
import re
import shutil
from pathlib import Path

import numba
import pytest

from granular.engine import cache as kc

PACKAGE = Path(kc.__file__).resolve().parents[1]


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A copy of the real package's sources in ``tmp_path`` (``granular/``), the cache
    settings restored afterwards."""
    copy = tmp_path / "granular"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    # numba is imported: the function also points numba.config at the folder; restore it
    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)
    return copy


def _touch(path):
    path.write_text(path.read_text() + "\n# edited\n")


def test_the_key_covers_the_kernels_and_what_they_import(package):
    """The kernel sources are the engine modules that import numba and, transitively, the
    package modules they import (the time-step constants the corrector compiles in); none
    of the analysis, io, plots, pipeline or studies modules, nor the engine's Python side."""
    names = {str(p.relative_to(package)) for p in kc.kernel_sources(package / "engine")}
    for kernel in ("contact.py", "integrate.py", "neighbours.py", "parallel.py", "prefetch.py",
                   "state.py", "status.py"):
        assert f"engine/{kernel}" in names, kernel
    assert "model/timestep.py" in names
    assert not any(n.split("/")[0] in ("analysis", "io", "plots", "pipeline", "studies")
                   for n in names), names
    assert "engine/engine.py" not in names and "engine/runs.py" not in names


@pytest.mark.parametrize("edited", ["plots/paper.py", "analysis/tables.py", "analysis/stress.py",
                                    "studies/stability/report.py", "io/datasets.py",
                                    "engine/engine.py", "pipeline/simulation.py", "cli.py"])
def test_editing_a_figure_study_or_table_keeps_the_cache(package, edited):
    """The same folder (and its compiled kernels) after an edit outside the kernels' sources."""
    first = kc.use_source_keyed_cache(package / "engine")
    (first / "integrate-advance.nbi").write_text("compiled")
    os.environ.pop("NUMBA_CACHE_DIR")
    _touch(package / edited)
    again = kc.use_source_keyed_cache(package / "engine")
    assert again == first and (first / "integrate-advance.nbi").exists()


@pytest.mark.parametrize("edited", ["engine/contact.py", "engine/state.py", "model/timestep.py"])
def test_editing_a_kernel_or_its_imports_gives_a_new_folder_and_drops_the_old(package, edited):
    first = kc.use_source_keyed_cache(package / "engine")
    assert first.is_dir() and os.environ["NUMBA_CACHE_DIR"] == str(first)
    assert numba.config.CACHE_DIR == str(first)
    os.environ.pop("NUMBA_CACHE_DIR")
    _touch(package / edited)                 # a callee changed, not its caller
    second = kc.use_source_keyed_cache(package / "engine")
    assert second != first and second.is_dir() and not first.exists()


def test_the_key_covers_names_and_contents(package):
    k0 = kc.source_key(package / "engine")
    (package / "engine" / "prefetch.py").rename(package / "engine" / "prefetch2.py")
    assert kc.source_key(package / "engine") != k0


def test_the_key_is_kept_on_disk_for_exactly_these_sources(package):
    """A process reads the key of unchanged sources from the package's store instead of
    reading every source's imports; any edit makes it derive the key again."""
    engine = package / "engine"
    assert kc.kept_source_key(engine) == kc.source_key(engine)
    (store,) = (package / "__pycache__").glob("kernel-key-*.json")
    store.write_text('{"source_key": "from-the-store"}')
    assert kc.kept_source_key(engine) == "from-the-store"
    _touch(package / "plots" / "paper.py")
    assert kc.kept_source_key(engine) == kc.source_key(engine)
    assert not store.exists()


def test_the_installed_package_uses_its_kernel_folder():
    """Importing the engine pointed numba at ``engine/__pycache__/numba-<key of the sources>``
    (unless the user chose a folder)."""
    import granular.engine  # noqa: F401
    if os.environ.get("NUMBA_CACHE_DIR", "").startswith(str(PACKAGE)):
        assert numba.config.CACHE_DIR.endswith(kc.PREFIX + kc.source_key())


def test_a_folder_the_user_chose_is_kept(package, tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert kc.use_source_keyed_cache(package / "engine") is None
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")


# Two processes save different overloads of one kernel in the interleaving that breaks
# numba's own cache (issue #4807): both read the index before either writes it, A writes its
# index, B writes its index and data, A writes its data. Unlocked, both take data file 1 and
# the index names A's machine code for B's overload. Each step waits for the other process's
# signal file (each comes in milliseconds unless the lock holds B back); a wait gives up after
# WAIT s, so that with the lock (B blocked until A is done) the script still ends.
RACER = r"""
import os, sys, time
role, folder = sys.argv[1], sys.argv[2]
WAIT = 5.0

def signal(name):
    open(os.path.join(folder, name), "w").close()

def wait(name):
    t0 = time.monotonic()
    while not os.path.exists(os.path.join(folder, name)) and time.monotonic() - t0 < WAIT:
        time.sleep(0.01)

import numba
from numba.core.caching import IndexDataCacheFile
from granular.engine.cache import lock_numba_cache
if os.environ.get("RACE_LOCK") == "1":
    lock_numba_cache()
save_index, save_data = IndexDataCacheFile._save_index, IndexDataCacheFile._save_data

def patched_index(self, overloads):
    if role == "a":
        signal("a_read"); wait("b_read")
        save_index(self, overloads); signal("a_index")
    else:
        signal("b_read"); wait("a_index")
        save_index(self, overloads)

def patched_data(self, name, data):
    if role == "a":
        wait("b_done")
    save_data(self, name, data)

IndexDataCacheFile._save_index = patched_index
IndexDataCacheFile._save_data = patched_data
if role == "b":
    wait("a_read")
f = IndexDataCacheFile(os.path.join(folder, "cache"), "contact.kernel-10.py311", "stamp")
f.save(("sig", role), "code of " + role)
if role == "b":
    signal("b_done")
"""


def race(tmp_path, lock):
    import subprocess
    import sys

    from numba.core.caching import IndexDataCacheFile
    folder = tmp_path / ("locked" if lock else "unlocked")
    (folder / "cache").mkdir(parents=True)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(folder), RACE_LOCK="1" if lock else "0")
    procs = [subprocess.Popen([sys.executable, "-c", RACER, role, str(folder)], env=env)
             for role in ("a", "b")]
    assert [p.wait(timeout=60) for p in procs] == [0, 0]
    f = IndexDataCacheFile(str(folder / "cache"), "contact.kernel-10.py311", "stamp")
    return {role: f.load(("sig", role)) for role in ("a", "b")}


def test_overloads_saved_at_once_by_two_processes_keep_their_own_code(tmp_path):
    assert race(tmp_path, lock=True) == {"a": "code of a", "b": "code of b"}


def test_the_race_is_real_without_the_lock(tmp_path):
    """The interleaving above does corrupt numba's unlocked cache (else the test of the lock
    proves nothing): B's overload loads A's code, or is lost."""
    got = race(tmp_path, lock=False)
    assert got["b"] != "code of b"


def test_the_lock_is_on_in_a_process_that_loads_kernels():
    from numba.core.caching import IndexDataCacheFile

    import granular.engine.contact  # noqa: F401
    assert IndexDataCacheFile.save._granular_locked
    assert IndexDataCacheFile.load._granular_locked


def test_a_file_system_without_locks_still_caches(tmp_path, monkeypatch):
    """flock raising (a mount with no locks) leaves numba's own behaviour: saves and loads
    go through."""
    import fcntl

    from numba.core.caching import IndexDataCacheFile

    import granular.engine.contact  # noqa: F401   (the lock is on)

    def no_locks(fd, op):
        raise OSError(38, "Function not implemented")
    monkeypatch.setattr(fcntl, "flock", no_locks)
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    (tmp_path / "cache").mkdir()
    f = IndexDataCacheFile(str(tmp_path / "cache"), "contact.kernel-10.py311", "stamp")
    f.save(("sig", 1), "code")
    assert f.load(("sig", 1)) == "code"
    assert (tmp_path / kc.LOCK_NAME).exists()


# -- compiled once per machine --------------------------------------------------------

_COMPILER = """
import logging, os, sys, time
from granular.engine.cache import compile_once
logging.basicConfig(level=logging.INFO, format="%(message)s")
folder, start = sys.argv[1], float(sys.argv[2])
while time.time() < start:
    time.sleep(0.005)

def warm():
    with open(os.path.join(folder, "compiled_by"), "a") as fh:
        fh.write(f"{os.getpid()}\\n")
    time.sleep(1.5)

took = compile_once("test", warm, logging.getLogger("granular"), folder)
print(f"{took:.3f}")
"""


def test_jobs_started_together_compile_once_and_the_compiler_says_so(tmp_path):
    """Three processes reach their first engine at the same moment on a cold cache: one
    compiles (its warm-up runs once), saying so with the time it took; the others wait on
    the lock, then find the folder marked and compile nothing, silently."""
    import subprocess
    import sys
    import time
    start = time.time() + 2.0
    procs = [subprocess.Popen([sys.executable, "-c", _COMPILER, str(tmp_path), str(start)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(3)]
    out = [p.communicate(timeout=60) for p in procs]
    assert all(p.returncode == 0 for p in procs), out
    assert len((tmp_path / "compiled_by").read_text().split()) == 1
    took = sorted(float(o.strip()) for o, _ in out)
    assert took[:2] == [0.0, 0.0] and took[2] >= 1.5
    said = [e for _, e in out if "compiling the DEM kernels (test), first run only" in e]
    assert len(said) == 1 and re.search(r"compiled the DEM kernels \(test\) in \d+ s", said[0])
    assert (tmp_path / ".granular-compiled-test").exists()


def test_a_warm_cache_compiles_nothing_and_says_nothing(tmp_path, caplog):
    """With the folder marked, the warm-up is not run and nothing is logged; a kind is
    looked at once per process."""
    import logging
    (tmp_path / ".granular-compiled-warm").write_text("1 s\n")
    calls = []
    with caplog.at_level(logging.INFO, logger="granular"):
        assert kc.compile_once("warm", lambda: calls.append(1), logging.getLogger("granular"),
                               str(tmp_path)) == 0.0
    assert not calls and not caplog.records
    (tmp_path / ".granular-compiled-warm").unlink()
    assert kc.compile_once("warm", lambda: calls.append(1), logging.getLogger("granular"),
                           str(tmp_path)) == 0.0 and not calls        # once per process
