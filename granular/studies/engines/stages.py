"""The engines study's file-to-file step, as the workflow runs it."""

from ...analysis import tables
from ...io import datasets
from ...plots.studies import engines as figure
from ..written import write_study
from .report import markdown
from .summary import engines_dataset


def _how(ds):
    """A line on how a compaction's run was made: engine, scheme, dt, ranks, version."""
    a = ds.attrs
    def count(n, what):
        return f"{n} {what}" + ("s" if int(n) != 1 else "")

    if a.get("engine") == "lammps":
        return (f"LAMMPS {a['lammps_version']} on {count(a['lammps_ranks'], 'MPI rank')}, "
                f"velocity Verlet, dt = {float(ds['dt']):.3g} s (pair_style granular; "
                "docs/lammps.md)")
    return (f"granular {a['granular_version']}, velocity Verlet, dt = {float(ds['dt']):.3g} s, "
            f"{count(a.get('kernel_threads', 1), 'kernel thread')}")


def run_engines(runs, out_nc, out_md, out_png):
    """Write ``engines.nc`` and from it ``engines.md`` and ``engines.png``. ``runs``:
    ``(engine, scene, seed, compaction file)`` of every member, ``engine`` ``"granular"`` or
    a LAMMPS label (``"lammps"``, ``"lammps-2ranks"``)."""
    values, info, parents, scenes, engines = {}, {}, [], [], []
    for engine, scene, seed, compaction in runs:
        ds = datasets.open_dataset(compaction, "compact")
        parents.append(ds.attrs["dataset_id"])
        values[(engine, scene, seed)] = tables.quantities(ds)
        info.setdefault(engine, _how(ds))
        scenes += [scene] if scene not in scenes else []
        engines += [engine] if engine not in engines else []
    ds = engines_dataset(values, engines, scenes, info)
    return write_study(ds, "study-engines", {"runs": [list(r[:3]) for r in runs]},
                       sorted(set(parents)), "the paper's scenes on both engines",
                       out_nc, out_md, markdown, out_png, figure)
