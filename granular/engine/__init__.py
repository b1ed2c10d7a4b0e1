"""The DEM engine: contact law, neighbour lists, time integration and the run around them.

- :mod:`~granular.engine.state`       the state groups every kernel, snapshot and copy uses
- :mod:`~granular.engine.contact`     the contact law (Eq. 5) and torques (Eq. 4), row kernels
- :mod:`~granular.engine.neighbours`  Verlet lists from cell lists, history carried over
- :mod:`~granular.engine.integrate`   Gear-5 and velocity Verlet, the stepping loop
- :mod:`~granular.engine.parallel`    thread count and the fixed blocks of parallel runs
- :mod:`~granular.engine.prefetch`    a software prefetch the contact kernels use at large N
- :mod:`~granular.engine.status`      how a stretch of steps ended (one enum)
- :mod:`~granular.engine.engine`      the engine: set-up, guard, snapshot and restore, output
- :mod:`~granular.engine.runs`        the paper's settle and compact stages in memory
- :mod:`~granular.engine.cache`       numba's cache folder, keyed by the kernels' sources
- :mod:`~granular.engine.allocator`   large arrays kept in their own mappings

This is the only package that imports numba; importing it points numba's cache at the
folder of the kernels' sources (:mod:`granular.engine.cache`) before any kernel loads.
"""

from .cache import use_source_keyed_cache

use_source_keyed_cache()
