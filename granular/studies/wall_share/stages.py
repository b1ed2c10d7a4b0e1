"""The wall-share study's file-to-file step, as the workflow runs it."""

from ...analysis import tables
from ...io import datasets
from ...plots.studies import wall_share as figure
from ..written import write_study
from .report import markdown
from .summary import wall_share_dataset


def run_wall_share(runs, reference_file, cases, laws, out_nc, out_md, out_png):
    """Write ``wall_share.nc`` and from it ``wall_share.md`` and ``wall_share.png``.
    ``runs``: ``(variant, scene, seed, compaction file)`` of every member (the variant
    ``granular`` the scene's own members); ``reference_file`` the paper's values
    (``paper_reference.nc``), ``cases[scene]`` the paper's case of a scene or None;
    ``laws[variant]`` its ``contact.tangential`` fields as text."""
    values, parents, scenes, variants = {}, [], [], []
    for variant, scene, seed, compaction in runs:
        ds = datasets.open_dataset(compaction, "compact")
        parents.append(ds.attrs["dataset_id"])
        values[(variant, scene, seed)] = tables.quantities(ds)
        scenes += [scene] if scene not in scenes else []
        variants += [variant] if variant not in variants else []
    ref = datasets.open_dataset(reference_file, "paper-reference")
    parents.append(ref.attrs["dataset_id"])
    ds = wall_share_dataset(values, variants, scenes, laws, ref, cases)
    params = {"runs": [list(r[:3]) for r in runs], "cases": cases, "laws": laws}
    return write_study(ds, "study-wall-share", params, sorted(set(parents)),
                       "the tangential law's variants and the walls' share of the weight",
                       out_nc, out_md, markdown, out_png, figure)
