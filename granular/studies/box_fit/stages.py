"""The box fit's file-to-file step, as the workflow runs it."""

from ...analysis import tables
from ...io import datasets
from ...plots.studies import box_fit as figure
from ..written import write_study
from .report import markdown
from .summary import box_fit_dataset


def _sides(ds):
    """``(Lx, Ly)`` (m) of a compaction's box, from its walls."""
    w = ds["wall_position"]
    return tuple(float(w.sel(wall=f"{a}_max") - w.sel(wall=f"{a}_min")) for a in "xy")


def run_box_fit(runs, today, references, quantities, reference, out_nc, out_md, out_png,
                at=1.0):
    """Write ``box_fit.nc`` and from it ``box_fit.md`` and ``box_fit.png``.

    ``runs``: ``(box, scene, seed, compaction file)`` of every member, today's box ``today``
    (the scenes' own ensembles) among the boxes; ``references``: scene -> the paper's case
    of ``reference`` (``paper_reference.nc``); ``quantities``: the quantities fitted. Every
    member's table quantities are taken at ``at`` s of compaction as the table takes them
    (:func:`granular.analysis.tables.quantities`), its box's sides from its walls."""
    values, boxes, parents = {}, {}, []
    for box, scene, seed, compaction in runs:
        ds = datasets.open_dataset(compaction, "compact")
        parents.append(ds.attrs["dataset_id"])
        values[(box, scene, int(seed))] = tables.quantities(ds, at)
        boxes.setdefault(box, _sides(ds))
    ref = datasets.open_dataset(reference, "paper-reference")
    parents.append(ref.attrs["dataset_id"])
    paper = {(s, q): tables.paper_value(ref, case, q)
             for s, case in references.items() for q in quantities}
    ds = box_fit_dataset(values, boxes, today, paper, list(quantities))
    params = {"runs": [list(map(str, r[:3])) for r in runs], "today": today,
              "references": dict(references), "quantities": list(quantities), "at": at}
    return write_study(ds, "study-box-fit", params, sorted(set(parents)),
                       "the box the paper used: a fit over boxes",
                       out_nc, out_md, markdown, out_png, figure)
