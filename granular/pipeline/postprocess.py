"""The stages that analyse, as file-to-file steps: representative spheres, the stress field,
sweep summaries, the paper's values and its comparison table over ensembles. None of them
imports the engine or numba (a test reads the imports), so their jobs start quickly."""

import os

import yaml

from ..analysis import field, reading, spheres, stress, sweeps, tables
from ..io import datasets
from .params import stage_code
from .registry import READ_STUDIES


def run_spheres(state_file, out, spacing, radius):
    """Write ``spheres.nc``: representative spheres of ``radius`` (m) on a lattice of
    ``spacing`` (m) through the final state of ``state_file`` (settled or compaction)."""
    state, pid = datasets.open_state(state_file, ("settle", "compact"))
    axes, index, centres, measured = spheres.lattice(state, spacing, radius)
    lower, upper = stress.box_bounds(state)
    return datasets.write(datasets.spheres_dataset(axes, index, centres, radius, measured,
                                                   lower, upper),
                          out, "spheres", {"spacing": spacing, "radius": radius}, (pid,),
                          title="representative spheres", code=stage_code("spheres"))


def run_field(spheres_file, out, spacing):
    """Write ``field.nc``: the sphere stresses interpolated by 3-D cubic splines onto a grid
    of about ``spacing`` (m) from wall to wall, with principal stresses and directions."""
    ds = datasets.open_dataset(spheres_file, "spheres")
    axes = [ds[f"lattice_{a}"].values for a in "xyz"]
    lattice = spheres.lattice_values(axes, ds["lattice_index"].values, ds["stress"].values)
    grid = field.grid_for_box(ds["box_lower"].values, ds["box_upper"].values, spacing)
    out_ds = datasets.field_dataset(field.stress_field(*axes, lattice, *grid))
    return datasets.write(out_ds, out, "field", {"spacing": spacing},
                          (ds.attrs["dataset_id"],), title="stress field by cubic splines",
                          code=stage_code("field"))


def run_sweep_summary(compaction_files, out, friction, count, seed):
    """Write a sweep's ``summary.nc`` from its cases' compaction files (same order as the
    coordinates ``friction``, ``count``, ``seed``)."""
    loaded = [datasets.open_dataset(f, "compact") for f in compaction_files]
    ds = datasets.sweep_summary_dataset(sweeps.summarise(loaded), friction, count, seed)
    return datasets.write(ds, out, "sweep-summary",
                          {"friction": list(friction), "count": list(count), "seed": list(seed)},
                          [d.attrs["dataset_id"] for d in loaded], title="sweep summary",
                          code=stage_code("sweep-summary"))


def run_paper_reference(values_yaml, out):
    """Write ``paper_reference.nc``: the values the paper reports, from its YAML transcription."""
    with open(values_yaml, encoding="utf-8") as fh:
        values = yaml.safe_load(fh)
    return datasets.write(datasets.paper_reference_dataset(values), out, "paper-reference",
                          {"file": os.path.basename(values_yaml), "values": values},
                          title="values reported by Balevicius & Markauskas (2007)",
                          code=stage_code("paper-reference"))


def run_stress_table(scenes, reference_file, out_nc, out_csv, out_md, out_png, at=1.0,
                     studies=None):
    """Write the paper's table over ensembles: ``tables/stress_ensemble.nc`` (every member's
    quantities and the paper's values), then from it the csv, the Markdown and the figure.
    ``scenes`` maps a scene name to ``(reference case or None, {seed: compaction file})``;
    quantities are taken at ``at`` s of compaction (:func:`granular.analysis.tables.quantities`).
    ``studies`` maps a study of :data:`~granular.pipeline.registry.READ_STUDIES` to its
    dataset's file, None (or absent) where the run does not make it; the Markdown's section
    "Reading" reads them (:func:`granular.analysis.reading.markdown`)."""
    from ..plots.style import drawn_by  # matplotlib for the job that draws only
    from ..plots.tables import stress_ensemble
    ref = datasets.open_dataset(reference_file, "paper-reference")
    # a study's dataset the reading cannot use stops the stage before it writes anything
    read = {k: datasets.open_dataset(f, READ_STUDIES[k]) if f else None
            for k, f in (studies or {}).items()}
    for k, ds in read.items():
        if ds is not None:
            reading.check(k, ds)
    members, parents = {}, [ref.attrs["dataset_id"]]
    for name, (case, files) in scenes.items():
        by_seed = {}
        for seed, f in files.items():
            ds = datasets.open_dataset(f, "compact")
            parents.append(ds.attrs["dataset_id"])
            by_seed[int(seed)] = tables.quantities(ds, at)
        members[name] = (case, by_seed)
    params = {"at": at, "scenes": {n: {"reference": c, "seeds": sorted(int(s) for s in f)}
                                   for n, (c, f) in scenes.items()}}
    datasets.write(datasets.ensemble_dataset(members, ref), out_nc, "stress-table", params,
                   parents, title="the paper's table: ensembles of realisations",
                   code=stage_code("stress-table"))
    written = datasets.open_dataset(out_nc, "stress-table")
    table = tables.statistics(written)
    with datasets.atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    datasets.write_text(out_md, tables.markdown(table) + "\n" + reading.markdown(written, read))
    with drawn_by(stage_code("stress-table")):
        stress_ensemble(written, out_png)
    return written
