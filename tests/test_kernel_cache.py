"""The numba cache folder follows the package's source (granular._kernel_cache)."""

import os

import numba

from granular import _kernel_cache as kc


def fake_package(tmp_path, monkeypatch):
    pkg = tmp_path / "granular"
    pkg.mkdir()
    (pkg / "contact.py").write_text("A = 1\n")
    (pkg / "integrate.py").write_text("B = 2\n")
    monkeypatch.setattr(kc, "PACKAGE", pkg)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    # numba is imported: the function also points numba.config at the folder; restore it
    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)
    return pkg


def test_a_change_to_any_module_gives_a_new_folder_and_drops_the_old(tmp_path, monkeypatch):
    pkg = fake_package(tmp_path, monkeypatch)
    first = kc.use_source_keyed_cache()
    assert first.is_dir() and os.environ["NUMBA_CACHE_DIR"] == str(first)
    assert numba.config.CACHE_DIR == str(first)
    (first / "integrate-advance.nbi").write_text("stale")
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert kc.use_source_keyed_cache() == first              # same source: same cache
    assert (first / "integrate-advance.nbi").exists()
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    (pkg / "contact.py").write_text("A = 3\n")               # a callee changed, not its caller
    second = kc.use_source_keyed_cache()
    assert second != first and second.is_dir() and not first.exists()


def test_the_key_covers_names_and_contents(tmp_path, monkeypatch):
    pkg = fake_package(tmp_path, monkeypatch)
    k0 = kc.source_key()
    (pkg / "integrate.py").rename(pkg / "integrate2.py")
    assert kc.source_key() != k0


def test_a_folder_the_user_chose_is_kept(tmp_path, monkeypatch):
    fake_package(tmp_path, monkeypatch)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert kc.use_source_keyed_cache() is None
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")
