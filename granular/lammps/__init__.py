"""LAMMPS as a second engine, and other codes' runs read into this project's datasets.

Modules: ``deck.py`` (a scene as a LAMMPS input deck: the law in ``pair_style granular``, the
radius binning of Hooke's stiffness, walls, gravity, the dumps), ``dumps.py`` (the one reader
of LAMMPS and LIGGGHTS dumps, text or gzip, as state dicts), ``worker.py`` (one run on every
MPI rank, started by ``mpiexec``), ``runs.py`` (settle and compact on K ranks, giving the
engine's results), ``imports.py`` (dumps of runs made elsewhere as this project's datasets).

This layer sits beside the engine: it imports ``sources``, ``model``, ``analysis`` and the
engine's numba-free parts (its result and failure types, ``walls``); ``pipeline`` and
``cli`` import it. LAMMPS itself (and mpi4py) is imported only by ``worker.py``, in the MPI
processes. docs/lammps.md says how a scene maps onto LAMMPS and what departs.
"""

from functools import lru_cache
from importlib import metadata


@lru_cache(maxsize=1)       # asked for every lammps scene's parameters while a run is planned
def version():
    """The installed LAMMPS wheel's version (``pip install lammps``: its package metadata;
    LAMMPS is not loaded), or None without one."""
    try:
        return metadata.version("lammps")
    except metadata.PackageNotFoundError:
        return None
