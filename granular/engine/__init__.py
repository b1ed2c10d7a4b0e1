"""The DEM engine: contact law, neighbour lists, time integration and the run around them.

- :mod:`~granular.engine.state`       the state groups every kernel, snapshot and copy uses
                                      (particles, list, walls, law, stepping, records, blocks)
- :mod:`~granular.engine.contact`     the contact law (Eq. 5) and torques (Eq. 4), row kernels,
                                      and the law's elastic energy
- :mod:`~granular.engine.neighbours`  Verlet lists from cell lists, history carried over, the
                                      rebuild and its tests
- :mod:`~granular.engine.integrate`   Gear-5 and velocity Verlet, the stepping loop
- :mod:`~granular.engine.parallel`    thread count and the fixed row blocks of parallel runs
- :mod:`~granular.engine.prefetch`    a software prefetch the contact kernels use at large N
- :mod:`~granular.engine.status`      how a run ended: the kernels' enum and the failure types
- :mod:`~granular.engine.walls`       the walls of a run as a scene or a state names them
- :mod:`~granular.engine.initial`     the initial state of particles that touch nothing, without
                                      the kernels
- :mod:`~granular.engine.guard`       the guard (energy balance, failure messages) and the
                                      last good copy
- :mod:`~granular.engine.engine`      the engine: set-up, running, snapshot and restore
- :mod:`~granular.engine.runs`        the paper's settle and compact stages in memory
- :mod:`~granular.engine.results`     what the stages return, whichever engine ran them
- :mod:`~granular.engine.cache`       numba's cache folder, keyed by the kernels' sources
- :mod:`~granular.engine.allocator`   large arrays kept in their own mappings

This is the only package that imports numba; importing it points numba's cache at the
folder of the kernels' sources (:mod:`granular.engine.cache`) before any kernel loads.
"""

from .cache import use_source_keyed_cache

use_source_keyed_cache()
