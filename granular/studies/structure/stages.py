"""The structure study's file-to-file step over the table's members (:func:`run_structure`,
stage ``study-structure``); a member's own ``structure.nc`` is
:func:`granular.studies.structure.member.measure_file`'s."""

import numpy as np

from ...analysis import stress, tables
from ...io import datasets
from ...io.datasets import STRUCTURE_SCALARS, STRUCTURE_WALLS
from ...plots.studies import structure as figure
from ..written import write_study
from .report import markdown
from .summary import BANDS, study_dataset


def measured_of(ds, wall_distance=None):
    """The :func:`granular.analysis.structure.measure` scalars, wall scalars, profiles and
    settings that a study takes, read back from a packing's ``structure.nc`` dataset ``ds``;
    the profiles interpolated onto ``wall_distance`` (m) where given (a member's bins follow
    its own mean radius)."""
    h = ds["wall_distance"].values
    profile = ds["density_profile"].values
    if wall_distance is not None:
        profile = np.stack([np.interp(wall_distance, h, row) for row in profile])
        h = wall_distance
    return {**{k: ds[k].values for k in STRUCTURE_SCALARS + STRUCTURE_WALLS},
            "cutoff": float(ds["neighbour_cutoff"]), "mean_diameter": float(ds["mean_diameter"]),
            "profile": profile, "walls_measured": list(ds["lateral_wall"].values),
            "wall_distance": h,
            "settings": {k[len("structure_"):]: v for k, v in ds.attrs.items()
                         if k.startswith("structure_")}}


def run_structure(members, out_nc, out_md, out_png, at=1.0):
    """Write the study's ``structure.nc`` over the members and from it ``structure.md`` and
    ``structure.png``. ``members``: ``(scene, seed, structure file, compaction file)`` of
    every member, the structure file its settled packing's
    (:func:`~granular.studies.structure.member.measure_file`), the compaction's Eq. 1
    stresses taken at ``at`` s as the table takes them
    (:func:`granular.analysis.tables.quantities`) and the lateral walls' pressure by height
    from its final state (:func:`granular.analysis.stress.lateral_wall_pressure`). Every
    member's profiles are put on the first member's distances from the walls. Returns the
    dataset as written."""
    values, parents, scenes, grid = {}, [], [], None
    for scene, seed, structure_path, compaction in members:
        st = datasets.open_dataset(structure_path, "structure")
        measured = measured_of(st, grid)
        grid = measured["wall_distance"]
        ds = datasets.open_dataset(compaction, "compact")
        parents += [st.attrs["dataset_id"], ds.attrs["dataset_id"]]
        quantities = tables.quantities(ds, at)
        quantities["lateral_pressure"] = stress.lateral_wall_pressure(
            datasets.state_from_dataset(ds), BANDS)
        values[(scene, int(seed))] = (measured, quantities)
        scenes += [scene] if scene not in scenes else []
    ds = study_dataset(values, scenes)
    params = {"members": [list(map(str, m[:2])) for m in members], "at": at}
    return write_study(ds, "study-structure", params, sorted(set(parents)),
                       "the structure of the table's packings",
                       out_nc, out_md, markdown, out_png, figure)
