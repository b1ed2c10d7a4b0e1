"""The suite's file-to-file steps, as the workflow runs them."""

import os

from ...io import datasets
from ...pipeline.params import stage_code
from ..written import write_study
from .cases import FACTOR, cases, deep_column_case
from .report import markdown, suite_dataset
from .trial import run_case


def run_suite(out, duration=0.5, factor=FACTOR, names=None):
    """Write the suite's records (``stability_cases.nc``)."""
    selected = [c for c in cases(duration) if names is None or c.name in names]
    records = [run_case(c, os.path.dirname(os.path.abspath(out)), factor) for c in selected]
    return datasets.write(suite_dataset(records, factor), out, "study-stability",
                          {"duration": duration, "factor": factor,
                           "cases": [c.name for c in selected]},
                          title="stability suite: the cases",
                          code=stage_code("study-stability-cases"))


def run_column(out, count=20000, duration=1.0, factor=FACTOR):
    """Write the deep column's record (``deep_column.nc``)."""
    c = deep_column_case(count, duration)
    rec = run_case(c, os.path.dirname(os.path.abspath(out)), factor)
    return datasets.write(suite_dataset([rec], factor), out, "study-stability",
                          {"count": count, "duration": duration, "factor": factor},
                          title="stability suite: the deep column",
                          code=stage_code("study-deep-column"))


def run_table(inputs, out_nc, out_md):
    """Write ``stability.nc`` (every case of ``inputs``) and its table ``stability.md``."""
    loaded = [datasets.open_dataset(f, "study-stability") for f in inputs]
    merged = datasets.concat(loaded, "case")
    merged.attrs = {"too_large_factor": loaded[0].attrs.get("too_large_factor", FACTOR)}
    return write_study(merged, "study-stability-table", {},
                       [d.attrs["dataset_id"] for d in loaded], "stability suite", out_nc,
                       out_md, markdown)
