"""The house style of the figures and their writing (docs/physics.md, "Figures and the paper's
values").

Style: the non-interactive Agg backend; sized for one journal column (:data:`FIGSIZE`: 3.5 in
wide, 2-D plots 2.6-3.0 in high, 3-D views up to 4.5 in; the two mid-sections, whose equal
aspect fixes their shape, 2.6 x 3.0 in so that they carry no empty margin); fonts 7-8 pt
(:data:`STYLE`); mathtext labels with units; perceptually uniform colour maps (viridis,
:data:`CMAP`) and the colour-blind-safe Okabe-Ito line colours (:data:`COLORS`); PNG at
300 dpi (:data:`DPI`) with matplotlib's constrained layout ("compressed" for the fixed-aspect
mid-sections), never ``bbox_inches="tight"``, so a figure's pixel size is exactly
``FIGSIZE[name] * DPI``.

Writing: :func:`_figure` opens a figure in this style and closes it on leaving, also when
saving fails; :func:`_save` writes the PNG atomically through
:func:`granular.io.datasets.atomic_path` (a temporary file in the same folder, mode 0644,
renamed onto the target, so a reader never sees half a file and a failed save leaves nothing
behind). The PNG's ``Software`` metadata names the granular and matplotlib versions, its
``Source`` the granular version and the ``dataset_id`` of the datasets drawn
(:func:`_sources`).
"""

import contextlib
import contextvars
import json

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from .. import __version__  # noqa: E402
from ..io.datasets import atomic_path  # noqa: E402

DPI = 300
"""Resolution of every PNG (dots per inch)."""

FIGSIZE = {
    "settling_snapshot": (3.5, 4.5),
    "assembly": (3.5, 4.0),
    "reactions": (3.5, 2.8),
    "normal_stresses": (3.5, 2.8),
    "sigma33_midsection": (2.6, 3.0),
    "principal_trajectories": (2.6, 3.0),
    "stress_vs_N": (3.5, 3.0),
    "walls_vs_mu": (3.5, 3.0),
    "solid_fraction_vs_mu": (3.5, 2.6),
    "stress_ensemble": (7.2, 5.6),
    "janssen": (7.0, 2.9),
    "structure": (7.2, 3.8),
    "box_fit": (7.0, 3.0),
}
"""Figure sizes (width, height) in inches, by function (or sweep file) name."""

STYLE = {
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "legend.fontsize": 7,
    "legend.title_fontsize": 7,
    "axes.linewidth": 0.6,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.minor.width": 0.4,
    "ytick.minor.width": 0.4,
    "xtick.major.size": 3.0,
    "ytick.major.size": 3.0,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "lines.linewidth": 1.0,
    "lines.markersize": 3.5,
    "legend.frameon": False,
    "legend.handlelength": 1.8,
    "mathtext.fontset": "dejavusans",
    "savefig.dpi": DPI,
    "figure.dpi": 100,
    "image.cmap": "viridis",
}
"""Matplotlib rc settings applied (locally) while a figure is drawn."""

COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
          "#F0E442")
"""Okabe-Ito colour-blind-safe line colours, in order of use."""

CMAP = "viridis"
PARTICLE_COLOR = "#d39a4a"
"""Colour of the particles of Fig. 2 (no quantity is mapped to colour there)."""


def _sources(*datasets):
    """The PNG's ``Source``: the granular version and the ``dataset_id`` of ``datasets``."""
    ids = [ds.attrs.get("dataset_id") for ds in datasets if ds is not None]
    ids = [i for i in ids if i]
    return f"granular {__version__}" + (f"; datasets {' '.join(ids)}" if ids else "")


_CODE = contextvars.ContextVar("granular_figure_code", default=None)


@contextlib.contextmanager
def drawn_by(code):
    """Within the block, every PNG written records ``code`` (a
    :class:`granular.io.provenance.Code`: the figure's code) as the text chunks
    ``granular_code``, ``granular_code_of`` and ``granular_commit``, as datasets do."""
    token = _CODE.set(code)
    try:
        yield
    finally:
        _CODE.reset(token)


def _save(fig, out, sources=""):
    """Write ``fig`` to ``out`` as PNG at :data:`DPI`, atomically
    (:func:`granular.io.datasets.atomic_path`): on failure ``out`` is left as it was and no
    temporary file remains. The metadata name the software, the datasets drawn and, within
    :func:`drawn_by`, the figure's code."""
    metadata = {"Software": f"granular {__version__}, matplotlib {matplotlib.__version__}",
                "Source": sources or f"granular {__version__}"}
    code = _CODE.get()
    if code is not None:
        metadata.update(granular_code=code.fingerprint, granular_code_of=code.key)
        if code.commit:
            metadata["granular_commit"] = code.commit
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI, metadata=metadata)


@contextlib.contextmanager
def _figure(name, layout="constrained", **kwargs):
    """A new figure of size ``FIGSIZE[name]`` with :data:`STYLE` and a constrained layout
    (``"compressed"`` for fixed-aspect axes with a colour bar), closed on leaving."""
    with plt.rc_context(STYLE):
        fig = plt.figure(figsize=FIGSIZE[name], layout=layout, **kwargs)
        try:
            yield fig
        finally:
            plt.close(fig)


def _friction(ds):
    """μ from the dataset's ``parameters`` attribute, or None."""
    try:
        mu = json.loads(ds.attrs.get("parameters", "{}")).get("contact", {}).get("friction")
    except (TypeError, ValueError, AttributeError):
        return None
    return None if mu is None else float(mu)


def _require(ds, names, what):
    """Refuse a dataset that lacks any of the variables ``names``, naming it and ``what``."""
    missing = [n for n in names if n not in ds.variables]
    if missing:
        src = ds.encoding.get("source", "dataset")
        raise ValueError(f"{what}: {src} lacks the variables {missing}")
