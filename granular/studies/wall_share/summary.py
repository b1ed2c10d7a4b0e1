"""The wall-share study's dataset: every run's table quantities per variant of the tangential
law, scene and seed, each variant's paired difference from this project's law, and the
paper's values.

Units: quantities SI (:data:`granular.analysis.quantities.QUANTITIES`, compression negative);
``difference`` and ``difference_se`` in standard deviations of the reference law's ensemble
(1); ``paper_<quantity>`` in the quantity's unit.
"""

from ...analysis.quantities import QUANTITIES
from ...analysis.tables import paper_value
from ...io.variables import variable
from ..engines.summary import labelled_dataset

REFERENCE = "granular"
"""The variant the others are compared with: the scenes' own members (this project's law)."""


def wall_share_dataset(values, variants, scenes, laws, reference, cases):
    """The dataset over ``tangential`` (:data:`REFERENCE` first), ``scene``, ``seed`` and
    ``quantity``: ``values[(variant, scene, seed)]`` are a run's quantities (a dict);
    ``laws[variant]`` its ``contact.tangential`` fields as text; ``reference`` the
    ``paper_reference.nc`` dataset and ``cases[scene]`` the paper's case of a scene (or
    None). Has ``difference`` and ``difference_se``
    (:func:`granular.studies.engines.summary.labelled_dataset`) and ``paper_<quantity>``
    over ``scene``."""
    ds = labelled_dataset(values, variants, scenes, "wall_share", "tangential",
                          "tangential_law", laws, REFERENCE)
    for q in QUANTITIES:
        ds[f"paper_{q.name}"] = variable(
            f"paper_{q.name}", [paper_value(reference, cases.get(s), q.name) for s in scenes],
            dataset="wall_share")
    return ds
