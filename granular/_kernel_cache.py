"""Where numba caches the compiled kernels: a folder keyed by the package's source.

numba's ``cache=True`` checks only the source file of the function it loads: a kernel in
``integrate.py`` that inlines or calls one of ``contact.py`` is loaded from the cache unchanged
after ``contact.py`` changed, with the old callee compiled into it (wrong results or a crash
when the callee's arguments changed). So unless the user chose a folder
(``NUMBA_CACHE_DIR``), the kernels are cached under
``granular/__pycache__/numba-<hash of every granular/*.py>``: any change to the package
starts a fresh cache, and the folders of earlier sources are removed.
"""

import hashlib
import os
import shutil
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
PREFIX = "numba-"


def source_key():
    """12 hex digits of the SHA-256 of the package's Python sources, in path order."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        h.update(str(path.relative_to(PACKAGE)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def use_source_keyed_cache():
    """Point numba's cache at this source's folder (no change when ``NUMBA_CACHE_DIR`` is set).
    Returns the folder, or None when the user chose one or the package folder is read-only
    (numba then falls back to its own user-wide cache)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    root = PACKAGE / "__pycache__"
    folder = root / (PREFIX + source_key())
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
