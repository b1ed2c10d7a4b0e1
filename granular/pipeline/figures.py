"""The figure stages, as file-to-file steps: a paper figure of a scene and the sweep figures.
Numba-free, like :mod:`granular.pipeline.postprocess`."""

import os

from ..io import datasets
from ..plots import paper, sweeps
from ..plots.style import drawn_by
from .params import figure_code, stage_code


def run_figure(function, dataset_file, out):
    """Draw the paper figure ``function`` (a name of :mod:`granular.plots.paper`, e.g.
    ``settling_snapshot``) from ``dataset_file`` into the PNG ``out``."""
    draw = getattr(paper, function, None)
    if not callable(draw) or function.startswith("_"):
        raise ValueError(f"figure function {function!r} is not allowed: it must be a figure "
                         f"of granular.plots.paper")
    with drawn_by(figure_code(function)):
        draw(datasets.open_dataset(dataset_file), out)


def run_sweep_figures(summary_file, out_dir):
    """Draw a sweep's figures from its ``summary.nc`` into ``out_dir``; returns their paths."""
    with drawn_by(stage_code("sweep-figures")):
        return sweeps.sweep_figures(datasets.open_dataset(summary_file, "sweep-summary"),
                                    os.fspath(out_dir))
