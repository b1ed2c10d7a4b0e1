"""The figure of the paper's table: each quantity's ensemble with the paper's value marked,
from ``tables/stress_ensemble.nc`` (:func:`granular.io.datasets.ensemble_dataset`).

Units: as :data:`granular.analysis.tables.QUANTITIES` display them (Pa; % and per mille for
fractions and strains). One panel per quantity, one column of points per scene: the
members (grey dots), their mean ± one standard deviation (black bar), their range (thin
line) and the paper's value (red cross, where it gives one). Style and writing:
:mod:`granular.plots.style`.
"""

import textwrap

import numpy as np

from ..analysis.quantities import QUANTITIES
from ..analysis.tables import summary
from .style import COLORS, _figure, _require, _save, _sources

COLUMNS = 6


def stress_ensemble(ensemble, out):
    """Draw every quantity of the table's ensemble dataset against the paper's value to
    ``out`` (PNG)."""
    _require(ensemble, [q.name for q in QUANTITIES], "stress_ensemble")
    scenes = ensemble["scene"].values.astype(str)
    rows = -(-len(QUANTITIES) // COLUMNS)
    with _figure("stress_ensemble") as fig:
        axes = fig.subplots(rows, COLUMNS, squeeze=False).ravel()
        rng = np.random.default_rng(0)          # the dots' sideways jitter only
        for ax, q in zip(axes, QUANTITIES):
            for k, scene in enumerate(scenes):
                v = ensemble[q.name].sel(scene=scene).values * q.scale
                v = v[np.isfinite(v)]
                s = summary(v, float(ensemble[f"paper_{q.name}"].sel(scene=scene)) * q.scale)
                ax.plot(k + rng.uniform(-0.12, 0.12, len(v)), v, "o", ms=2.0,
                        color="0.6", zorder=1)
                ax.plot([k + 0.22] * 2, [s["min"], s["max"]], color="k", lw=0.5)
                ax.errorbar(k + 0.22, s["mean"], yerr=s["std"] if np.isfinite(s["std"]) else 0,
                            fmt="s", ms=2.5, color="k", capsize=1.5, lw=0.9, zorder=3)
                if np.isfinite(s["paper"]):
                    ax.plot(k + 0.22, s["paper"], "x", ms=5, mew=1.2, color=COLORS[1],
                            zorder=4)
            ax.set_title("\n".join(textwrap.wrap(q.symbol, 24)), fontsize=5.5)
            ax.set_xticks(range(len(scenes)), scenes, fontsize=5, rotation=20)
            ax.set_xlim(-0.5, len(scenes) - 0.3)
            ax.tick_params(axis="y", labelsize=5)
            if q.unit:
                ax.set_ylabel(q.unit, fontsize=6, labelpad=1)
        for ax in axes[len(QUANTITIES):]:
            ax.set_axis_off()
        handles = [axes[0].plot([], [], "o", ms=2.0, color="0.6")[0],
                   axes[0].errorbar([], [], yerr=[], fmt="s", ms=2.5, color="k")[0],
                   axes[0].plot([], [], "x", ms=5, mew=1.2, color=COLORS[1])[0]]
        fig.legend(handles, ["members (seeds)", "mean ± std; line: min–max", "paper"],
                   loc="outside lower center", ncols=3)
        _save(fig, out, _sources(ensemble))
