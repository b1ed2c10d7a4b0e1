"""The structure study's file-to-file steps: one packing's ``structure.nc``
(:func:`measure_file`) and the study over the table's members (:func:`run_structure`).

Neither is a registry stage yet: their provenance is the code of the functions named in
:data:`MEMBER_CODE` and :data:`STUDY_CODE`, which the registry's rows (``structure``,
``study-structure``) would name as their entry points."""

import numpy as np

from ...analysis import stress, structure, tables
from ...io import datasets
from ...io.provenance import code
from ...plots.studies import structure as figure
from ...plots.style import drawn_by
from .report import markdown
from .summary import BANDS, study_dataset

MEMBER_CODE = ("granular.studies.structure.stages:measure_file",)
"""Entry points of a packing's structure."""

STUDY_CODE = ("granular.studies.structure.stages:run_structure",)
"""Entry points of the study."""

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
                          code=code("structure", MEMBER_CODE))


def run_structure(members, out_nc, out_md, out_png, at=1.0, **options):
    """Write the study's ``structure.nc`` over the members and from it ``structure.md`` and
    ``structure.png``. ``members``: ``(scene, seed, state file, compaction file)`` of every
    member, the state file the one measured (its settled.nc), the compaction's Eq. 1
    stresses taken at ``at`` s as the table takes them
    (:func:`granular.analysis.tables.quantities`) and the lateral walls' pressure by height
    from its final state (:func:`granular.analysis.stress.lateral_wall_pressure`). Every
    member's profiles use the bins of the first member's radii. ``options`` as
    :func:`granular.analysis.structure.measure` takes. Returns the dataset as written."""
    values, parents, scenes, bins = {}, [], [], {}
    for scene, seed, state_path, compaction in members:
        if not bins:
            state, _ = datasets.open_state(state_path, STATES)
            bins["bin_width"], bins["depth"] = _bins(state["radius"])
        measured, did = measure_state(state_path, **bins, **options)
        ds = datasets.open_dataset(compaction, "compact")
        parents += [did, ds.attrs["dataset_id"]]
        quantities = tables.quantities(ds, at)
        quantities["lateral_pressure"] = stress.lateral_wall_pressure(
            datasets.state_from_dataset(ds), BANDS)
        values[(scene, int(seed))] = (measured, quantities)
        scenes += [scene] if scene not in scenes else []
    ds = study_dataset(values, scenes)
    datasets.write(ds, out_nc, "study-structure",
                   {"members": [list(map(str, m[:2])) for m in members], "at": at,
                    **{k: v for k, v in options.items()}},
                   sorted(set(parents)), title="the structure of the table's packings",
                   code=code("study-structure", STUDY_CODE))
    written = datasets.open_dataset(out_nc, "study-structure")
    datasets.write_text(out_md, markdown(written))
    with drawn_by(code("study-structure", STUDY_CODE)):
        figure(written, out_png)
    return written
