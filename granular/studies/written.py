"""A study's outputs written one way: its dataset (with provenance, atomically), then its
Markdown and figure made from the dataset as read back, so that every number they show is
the file's."""

from ..io import datasets
from ..pipeline.params import stage_code


def write_study(ds, stage, params, parents, title, out_nc, out_md, markdown, out_png=None,
                figure=None):
    """Write ``ds`` to ``out_nc`` as stage ``stage``'s dataset (``params``, ``parents`` ids,
    ``title``), then ``markdown(written)`` to ``out_md`` and, where given, ``figure(written,
    out_png)`` drawn under the stage's code. Returns the dataset as written."""
    code = stage_code(stage)
    datasets.write(ds, out_nc, stage, params, parents, title=title, code=code)
    written = datasets.open_dataset(out_nc, stage)
    datasets.write_text(out_md, markdown(written))
    if figure is not None:
        from ..plots.style import drawn_by  # matplotlib only for a study that draws
        with drawn_by(code):
            figure(written, out_png)
    return written
