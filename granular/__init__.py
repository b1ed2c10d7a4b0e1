"""granular: DEM stress analysis of granular material (Balevičius & Markauskas, 2007).

Modules, one job each:

- :mod:`granular.scene`      validated scene parameters (YAML / mapping)
- :mod:`granular.generate`   initial particles on the paper's 0.1 m grid
- :mod:`granular.neighbours` Verlet lists built from cell lists, history carried over
- :mod:`granular.contact`    the paper's contact law (Eq. 5) and torques (Eq. 4)
- :mod:`granular.prefetch`   a software prefetch the contact kernels use at large N
- :mod:`granular.integrate`  Gear-5 predictor-corrector and velocity Verlet
- :mod:`granular.timestep`   contact periods, ``auto`` dt and the stability bound
- :mod:`granular.simulate`   the state, the stepping loop, the settle and compact stages
- :mod:`granular.datasets`   netCDF datasets with provenance, written atomically
- :mod:`granular.cli`        ``granular run`` and friends
"""

__version__ = "0.1.0"

from ._kernel_cache import use_source_keyed_cache  # noqa: E402

use_source_keyed_cache()
