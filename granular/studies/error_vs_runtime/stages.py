"""The study's file-to-file steps, as the workflow runs them: the analytic rows, the
compaction rows and the summary with its figure and table."""

from ...io import datasets
from ...pipeline.params import parameters, stage_code
from .cases import CASES, FRACTIONS, PHASES, SCHEMES, analytic_rows
from .compaction import COMPACTION_FRACTIONS, REFERENCE_FRACTION, compaction_rows
from .report import markdown
from .summary import TARGET, compaction_dataset, rows_dataset, summarise, with_spread


def run_analytic(out, repeat=3, fractions=FRACTIONS):
    """Write the analytic cases' rows (``analytic.nc``)."""
    rows = analytic_rows(fractions=fractions, repeat=repeat)
    return datasets.write(rows_dataset(rows), out, "study-analytic",
                          {"cases": list(CASES), "schemes": list(SCHEMES),
                           "fractions": list(fractions), "phases": PHASES, "repeat": repeat},
                          title="error against run time: analytic cases",
                          code=stage_code("study-analytic"))


def run_compaction(scenes, out, duration=0.2, fractions=COMPACTION_FRACTIONS,
                   reference_fraction=REFERENCE_FRACTION):
    """Write the compaction study's rows (``compaction_dt.nc``); ``scenes`` maps a case name
    (e.g. ``compaction_mu0``) to ``(scene, settled state file)``."""
    rows, between, parents, params = [], {}, [], {}
    for name, (scene, settled) in scenes.items():
        ds = datasets.open_dataset(settled, "settle")
        parents.append(ds.attrs["dataset_id"])
        r, b = compaction_rows(scene, datasets.state_from_dataset(ds), name,
                               fractions=fractions, duration=duration,
                               reference_fraction=reference_fraction)
        rows += r
        between[name] = b
        params[name] = parameters(scene, "compact")
    return datasets.write(compaction_dataset(rows, between), out, "study-compaction",
                          {"scenes": params, "duration": duration, "fractions": list(fractions),
                           "reference_fraction": reference_fraction}, parents,
                          title="error against run time: the paper's compaction stage",
                          code=stage_code("study-compaction"))


def run_summary(inputs, out_nc, out_png, out_md, target=TARGET, ensemble=None, ensembles=None):
    """Write ``error_vs_runtime.nc`` (rows, fits, recommendation) from the row datasets
    ``inputs``, then its figure and table, drawn from the written file. With the table's
    ``ensemble`` (``tables/stress_ensemble.nc``) and ``ensembles`` (compaction case -> its
    scene there), σ33's spread over each scene's seeds is set beside its discretisation
    error (:func:`.summary.with_spread`)."""
    from ...plots.studies import error_vs_runtime  # matplotlib for the job that draws only
    loaded = [datasets.open_dataset(f, ("study-analytic", "study-compaction")) for f in inputs]
    summary = summarise(loaded, target)
    parents = [d.attrs["dataset_id"] for d in loaded]
    if ensemble is not None and ensembles:
        spread = datasets.open_dataset(ensemble, "stress-table")
        summary = with_spread(summary, spread, ensembles)
        parents.append(spread.attrs["dataset_id"])
    datasets.write(summary, out_nc, "study-error-vs-runtime",
                   {"target": target, "ensembles": dict(ensembles or {})}, parents,
                   title="error against run time", code=stage_code("study-error-vs-runtime"))
    written = datasets.open_dataset(out_nc, "study-error-vs-runtime")
    error_vs_runtime(written, out_png)
    datasets.write_text(out_md, markdown(written))
    return written
