"""The study's file-to-file steps, as the workflow runs them."""

import numpy as np
import xarray as xr

from ...analysis.janssen import fit
from ...io import datasets
from ...io.variables import variable, variables
from ...pipeline.params import stage_code
from .report import markdown

_COLUMN_VARS = ("filled_mass", "bottom_force", "lateral_force", "column_weight",
                "bulk_density", "fill_height", "top", "settle_time", "mobilised_friction",
                "final_energy", "n_particles", "bottom_force_lowered",
                "mobilised_friction_lowered")
STATES = {"bottom lowered": ("bottom_force_lowered", "mobilised_friction_lowered"),
          "settled": ("bottom_force", "mobilised_friction")}
"""The two fits of each wall friction: the columns' state, and the variables of their
bottom load and mobilised friction (Janssen's assumption first)."""


def run_columns(out, side, heights, wall_friction, particle_friction=0.5, seed=1,
                max_time=20.0):
    """Settle the columns of one lateral wall friction, one per nominal fill height (in D),
    and write their measurements (``studies/janssen/mu{mu_w}.nc``)."""
    from .columns import column, measure  # the engine (numba) for the jobs that settle
    rows = [measure(column(side, h, wall_friction, particle_friction, seed, max_time))
            for h in heights]
    data = {k: [r[k] for r in rows] for k in _COLUMN_VARS}
    data["wall_friction"] = [wall_friction] * len(rows)
    data["nominal_height"] = list(heights)
    ds = xr.Dataset(variables("janssen", data))
    ds.attrs.update({"side": side, "particle_friction": particle_friction})
    params = {"side": side, "heights": list(heights), "wall_friction": wall_friction,
              "particle_friction": particle_friction, "seed": seed, "max_time": max_time}
    return datasets.write(ds, out, "study-janssen-columns", params,
                          title=f"Janssen columns, mu_w = {wall_friction:g}",
                          code=stage_code("study-janssen-columns"))


def janssen_dataset(columns):
    """The columns of every wall friction with Janssen's fit
    (:func:`granular.analysis.janssen.fit`) along ``fit``: one per state of :data:`STATES`
    and wall friction."""
    side = float(columns.attrs["side"])
    mus = sorted(set(columns["wall_friction"].values.tolist()))
    rows = []
    for state, (bottom, mobilised) in STATES.items():
        for mu in mus:
            sel = columns["wall_friction"].values == mu
            g = columns["column_weight"].values[sel] / columns["filled_mass"].values[sel]
            f = fit(columns["filled_mass"].values[sel], columns[bottom].values[sel] / g,
                    columns["bulk_density"].values[sel], side, mu)
            rows.append((state, mu, f, float(np.nanmean(columns["bulk_density"].values[sel])),
                         float(np.nanmean(columns[mobilised].values[sel]))))
    names = {"saturation_mass": "saturation_mass", "saturation_mass_se": "saturation_mass_se",
             "janssen_length": "length", "janssen_length_se": "length_se", "k_ratio": "k",
             "k_ratio_se": "k_se", "fit_misfit": "misfit"}
    ds = columns.copy()
    for name, field in names.items():
        ds[name] = variable(name, [getattr(r[2], field) for r in rows])
    ds["fit_state"] = variable("fit_state", [r[0] for r in rows])
    ds["fit_wall_friction"] = variable("fit_wall_friction", [r[1] for r in rows])
    ds["fit_bulk_density"] = variable("fit_bulk_density", [r[3] for r in rows])
    ds["fit_mobilised_friction"] = variable("fit_mobilised_friction", [r[4] for r in rows])
    return ds


def run_summary(inputs, out_nc, out_md, out_png):
    """Join the column files ``inputs``, fit Janssen's saturation per wall friction and write
    ``janssen.nc``, its Markdown report and its figure."""
    from ...plots.studies import janssen as draw  # matplotlib for the job that draws
    loaded = [datasets.open_dataset(f, "study-janssen-columns") for f in inputs]
    columns = datasets.concat(loaded, "column")
    columns.attrs = {k: loaded[0].attrs[k] for k in ("side", "particle_friction")}
    ds = janssen_dataset(columns)
    datasets.write(ds, out_nc, "study-janssen", {}, [d.attrs["dataset_id"] for d in loaded],
                   title="Janssen columns and fits", code=stage_code("study-janssen"))
    written = datasets.open_dataset(out_nc, "study-janssen")
    datasets.write_text(out_md, markdown(written))
    draw(written, out_png)
    return written
