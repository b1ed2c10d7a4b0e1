"""What the paper's table and the stress field report: each quantity's name in the files, its
long name and SI units, and how tables and figures show it; and the integrator schemes'
names in tables and figures.

Units: SI (Pa, Pa m-1, degree, 1 for fractions); compression negative. Pure data, so that the
variable table (:mod:`granular.io.variables`) and the writers use it without loading any
numerics. The values: :func:`granular.analysis.tables.quantities` (the table's, from a
``compaction.nc``) and :func:`granular.analysis.field.field_quantities` (the field's).
"""

from typing import NamedTuple

AXES = "xyz"


class Quantity(NamedTuple):
    """A quantity of the table or the field: its variable ``name``, ``long_name`` and SI
    ``units`` (the files), its ``symbol``, display ``scale`` and ``unit`` (the Markdown and
    figures) and where ``paper_reference.nc`` holds the paper's value (``(variable,)``,
    ``("stress_eq1", i, j)``, or None where the paper gives none)."""
    name: str
    long_name: str
    units: str
    symbol: str
    scale: float
    unit: str
    paper: tuple = None


QUANTITIES = (
    *(Quantity(f"eq1_{a}{b}", f"Eq. 1 stress s_{a}{b} at t = 1 s of compaction", "Pa",
               f"σ{i + 1}{j + 1} (Eq. 1)", 1.0, "Pa", ("stress_eq1", a, b))
      for i, a in enumerate(AXES) for j, b in enumerate(AXES)),
    *(Quantity(f"eq2_{a}{a}", f"Eq. 2 stress s_{a}{a} at t = 1 s of compaction", "Pa",
               f"σ{i + 1}{i + 1} (Eq. 2)", 1.0, "Pa") for i, a in enumerate(AXES)),
    Quantity("eq1_vs_eq2_zz", "(Eq. 1 - Eq. 2)/Eq. 2 of s_zz at t = 1 s", "1",
             "σ33: (Eq. 1 − Eq. 2)/Eq. 2 at 1 s", 100.0, "%"),
    Quantity("eq1_vs_eq2_max", "largest |Eq. 1 - Eq. 2|/|Eq. 2| of the normal stresses over "
             "the compaction", "1", "largest |Eq. 1 − Eq. 2|/|Eq. 2| over time", 100.0, "%",
             ("eq1_eq2_difference_max",)),
    Quantity("gap_zz", "Eq. 1 - Eq. 2 of s_zz at the end of compaction", "Pa",
             "σ33: Eq. 1 − Eq. 2 at the end", 1.0, "Pa"),
    Quantity("com_prediction", "centre-of-mass prediction W (1/2 - z_bar/H)/A of that gap",
             "Pa", "its centre-of-mass prediction W(½ − z̄/H)/A", 1.0, "Pa"),
    Quantity("vertical_strain", "vertical strain at t = 1 s", "1", "vertical strain at 1 s",
             1000.0, "‰", ("vertical_strain",)),
    Quantity("lateral_weight_fraction", "fraction of the weight on the lateral walls at "
             "t = 1 s", "1", "lateral-wall share of the weight", 100.0, "%",
             ("lateral_weight_fraction",)),
    Quantity("equilibrium_error", "equilibrium error |R_floor + R_lateral,z - W - T|/W at "
             "t = 1 s", "1", "equilibrium error at 1 s", 100.0, "%"),
    Quantity("equilibrium_error_min", "smallest equilibrium error over the compaction", "1",
             "smallest equilibrium error", 100.0, "%", ("equilibrium_error_min",)),
    Quantity("equilibrium_error_max", "largest equilibrium error over the compaction", "1",
             "largest equilibrium error", 100.0, "%", ("equilibrium_error_max",)),
    Quantity("solid_fraction", "solid fraction at the start of compaction", "1",
             "solid fraction", 1.0, ""),
)
"""The table's quantities, in its order."""

FIELD_QUANTITIES = (
    Quantity("field_sigma33_mean", "mean s_zz of the field on its mid-section y = const",
             "Pa", "field σ33, mid-section mean", 1.0, "Pa"),
    Quantity("field_sigma33_gradient", "slope d s_zz/dz of the mid-section's row means",
             "Pa m-1", "field dσ33/dz", 1.0, "Pa/m"),
    Quantity("field_sigma33_roughness", "RMS of s_zz about its row means on the mid-section",
             "Pa", "field σ33 roughness (RMS about the row means)", 1.0, "Pa"),
    Quantity("field_sigma1_tilt", "mean angle of the sigma_1 direction from the vertical on "
             "the mid-section", "degree", "σ1 tilt from the vertical", 1.0, "°"),
)
"""What a field shows (paper Figs. 9 and 10), on its mid-section (the grid plane y nearest
the middle, as those figures): :func:`granular.analysis.field.field_quantities`."""


SCHEME_LABELS = {"gear5": "Gear-5", "verlet": "Verlet"}
"""The integrator schemes (``integrator.scheme``) as tables and figures name them."""
