"""Compare two results folders file by file, bit for bit: the check that a change of the code's
shape left the workflow's data as they were.

    python tools/compare_results.py OLD_RESULTS NEW_RESULTS [--timing run_time,cpu_time,...]
                                    [--ignore-attrs dataset_id,parents,parameters,...]

For every netCDF file (by its path below the folder) every variable and coordinate must have
the same dims, dtype and values to the last bit (NaN where NaN), the same variable attributes,
and the same global attributes but for the ones that say when it was written (``created``,
``history``). Measured run times (``--timing``: the studies' wall and CPU times) differ from
run to run and are reported apart. CSV and Markdown tables must be the same text (the catalog
but for its ``created`` column; a table or figure showing run times is reported apart); PNG
figures the same pixels. Files in one folder only
are listed. ``--ignore-attrs`` leaves out global attributes (and the catalog's columns of the
same names): for a change that adds a parameter or changes the code, and so the datasets'
provenance, but must leave their numbers as they were. Prints one line per file and a
summary; exit status 1 when anything differs.
"""

import argparse
import sys
from pathlib import Path

import numpy as np
import xarray as xr

WHEN = ("created", "history")
TIMINGS = ("run_time", "cpu_time", "auto_run_time")
TIMED = ("studies/error_vs_runtime.md", "studies/stability.md", "studies/error_vs_runtime.png")
"""Files that show measured run times (a table's column, the figure's x axis)."""


def _same_array(a, b):
    """Same dtype, shape and bits (numbers: every byte, so NaN where NaN and -0.0 as -0.0)."""
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype.kind in "biufc":
        return np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()
    return bool(np.array_equal(a, b))


def compare_netcdf(a, b, timings=TIMINGS, ignore=()):
    """``(differences, timing differences)``: lists of what differs between two files."""
    out, timed = [], []
    with xr.open_dataset(a, decode_times=False) as x, xr.open_dataset(b, decode_times=False) as y:
        for name in sorted(set(x.variables) | set(y.variables)):
            if name not in x.variables or name not in y.variables:
                out.append(f"variable {name} in one file only")
                continue
            u, v = x.variables[name], y.variables[name]
            where = timed if name in timings else out
            if u.dims != v.dims:
                where.append(f"{name}: dims {u.dims} != {v.dims}")
            elif not _same_array(u.values, v.values):
                where.append(f"{name}: values differ")
            if u.attrs != v.attrs:
                out.append(f"{name}: attributes differ")
        ga = {k: v for k, v in x.attrs.items() if k not in WHEN + tuple(ignore)}
        gb = {k: v for k, v in y.attrs.items() if k not in WHEN + tuple(ignore)}
        for k in sorted(set(ga) | set(gb)):
            if str(ga.get(k)) != str(gb.get(k)):
                out.append(f"global attribute {k}: {ga.get(k)!r} != {gb.get(k)!r}")
    return out, timed


def compare_png(a, b):
    from matplotlib import image
    x, y = image.imread(a), image.imread(b)
    return [] if x.shape == y.shape and np.array_equal(x, y) else ["pixels differ"]


def _catalog(path, ignore=()):
    """The rows of a catalog without the time each file was written (nor ``ignore``)."""
    import csv
    with open(path, newline="") as fh:
        return [{k: v for k, v in row.items() if k != "created" and k not in ignore}
                for row in csv.DictReader(fh)]


def compare(old, new, timings=TIMINGS, ignore=()):
    """Compare the folders; returns ``(lines, n_different)``."""
    old, new = Path(old), Path(new)
    kinds = (".nc", ".png", ".csv", ".md")
    files = lambda root: {p.relative_to(root).as_posix() for p in root.rglob("*")   # noqa: E731
                          if p.suffix in kinds and not any(part.startswith(".")
                                                           for part in p.parts)}
    a, b = files(old), files(new)
    lines, bad = [], 0
    for rel in sorted(a ^ b):
        lines.append(f"ONLY IN {'OLD' if rel in a else 'NEW'}  {rel}")
        bad += 1
    for rel in sorted(a & b):
        x, y = old / rel, new / rel
        timed = []
        if rel.endswith(".nc"):
            diff, timed = compare_netcdf(x, y, timings, ignore)
        elif rel.endswith(".png"):
            diff = compare_png(x, y)
        elif rel.endswith("catalog.csv"):
            diff = [] if _catalog(x, ignore) == _catalog(y, ignore) else ["rows differ"]
        else:
            diff = [] if x.read_bytes() == y.read_bytes() else ["text differs"]
        if diff and rel in TIMED:
            diff, timed = [], [f"its run times ({diff[0]})"]
        if diff:
            bad += 1
            lines.append(f"DIFFERENT  {rel}: " + "; ".join(diff))
        elif timed:
            lines.append(f"same but timings  {rel} ({'; '.join(timed)})")
        else:
            lines.append(f"same  {rel}")
    n = len(a & b)
    lines.append(f"{n} files in both, "
                 f"{n - sum(1 for line in lines if line.startswith('DIFFERENT'))} "
                 f"the same (measured run times apart), {bad} different or in one folder only")
    return lines, bad


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--timing", default=",".join(TIMINGS),
                    help="variables holding measured run times (compared apart)")
    ap.add_argument("--ignore-attrs", default="",
                    help="global attributes left out of the comparison (comma-separated)")
    args = ap.parse_args(argv)
    ignore = tuple(a for a in args.ignore_attrs.split(",") if a)
    lines, bad = compare(args.old, args.new, tuple(args.timing.split(",")), ignore)
    print("\n".join(lines))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
