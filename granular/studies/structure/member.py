"""One packing's ``structure.nc`` (:func:`measure_file`, stage ``structure``), without the
study's figure: a member's job loads no matplotlib."""

import numpy as np

from ...analysis import structure
from ...io import datasets
from ...pipeline.params import stage_code

STATES = ("settle", "compact", "import-state")
"""Stages whose files hold a state that can be measured."""


def _bins(radius):
    """Profile bins (m): 0.05 and 5 mean diameters of ``radius`` (m)."""
    d = 2.0 * float(np.mean(radius))
    return 0.05 * d, 5.0 * d


def measure_state(path, bin_width=None, depth=None, **options):
    """``(measured, dataset id)`` of the state file ``path`` (settled.nc, or the final state
    of a compaction.nc): :func:`granular.analysis.structure.of_state` with ``options``, the
    profiles in bins of ``bin_width`` to ``depth`` (m; default :func:`_bins` of its radii)."""
    state, did = datasets.open_state(path, STATES)
    width, deep = _bins(state["radius"])
    measured = structure.of_state(state, bin_width=bin_width or width, depth=depth or deep,
                                  **options)
    return measured, did


def measure_file(state_path, out, **options):
    """Write ``structure.nc`` (:func:`granular.io.datasets.structure_dataset`) of the state
    file ``state_path``; ``options`` as :func:`granular.analysis.structure.measure` takes.
    Returns the dataset id."""
    measured, did = measure_state(state_path, **options)
    return datasets.write(datasets.structure_dataset(measured), out, "structure",
                          measured["settings"], [did], title="structure of the packing",
                          code=stage_code("structure"))
