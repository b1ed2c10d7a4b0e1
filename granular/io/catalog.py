"""The catalog of the datasets under a results folder, and the lineage of one dataset.

Every granular netCDF file carries ``dataset_id`` and ``parents`` (the ids of the datasets it
was made from; :mod:`granular.io.datasets`). :func:`build` scans a results folder and returns
one row per dataset; :func:`write` stores them as ``results/catalog.csv`` (the DESIGN's
catalog); :func:`lineage` follows a file's parents back to the roots.

A row is a dict with the keys of :data:`COLUMNS`:

``dataset_id``  16 hex digits
``path``        the file's path relative to the results folder (``/`` separated)
``stage``       the ``granular_stage`` attribute (generate, settle, compact, spheres, ...)
``scene``       the first folder below the results folder ('' for a file at its top)
``parents``     the parents' ids, space separated ('' for a root)
``created``     the ISO time the file was written
``code``        the fingerprint of the code that made it (``granular_code``,
                :mod:`granular.io.provenance`; '' where the file has none)
``code_of``     which code that is (``granular_code_of``: a stage, ``figure:<function>``)
``commit``      the git commit the code ran from (``granular_commit``; '' outside a checkout)

Files whose name ends in ``.tmp`` or starts with ``.`` (atomic writes in progress) and folders
starting with ``.`` are skipped; a ``.nc`` file that cannot be read, or is not a granular
dataset, is skipped and reported (a warning on the ``granular`` logger, and in ``errors``).
:func:`stale` picks the rows whose code differs from the code installed now. A figure (PNG)
records its code and the ids of the datasets it draws in its text chunks, so
:func:`lineage` starts from a figure too.
Command line: ``granular catalog [--results DIR] [--write] [--stale]``,
``granular lineage FILE``.
"""

import csv
import io
import json
import logging
import os

import netCDF4

from .datasets import DatasetError, atomic_path

log = logging.getLogger("granular.catalog")

COLUMNS = ("dataset_id", "path", "stage", "scene", "parents", "created", "code", "code_of",
           "commit")
CATALOG_NAME = "catalog.csv"


def _attrs(path):
    """Global attributes of a netCDF file (without reading its variables)."""
    try:
        with netCDF4.Dataset(path) as nc:
            attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
    except Exception as exc:    # netCDF4/HDF5 raise several types for damaged files
        raise DatasetError(f"{path}: not a readable netCDF file (truncated or damaged?): "
                           f"{exc}") from None
    if "granular_version" not in attrs or "dataset_id" not in attrs:
        raise DatasetError(f"{path}: a netCDF file, but not a granular dataset "
                           f"(no 'granular_version'/'dataset_id' attribute)")
    return attrs


def _row(attrs, rel):
    parts = rel.split("/")
    return {"dataset_id": str(attrs["dataset_id"]),
            "path": rel,
            "stage": str(attrs.get("granular_stage", "")),
            "scene": parts[0] if len(parts) > 1 else "",
            "parents": " ".join(str(attrs.get("parents", "")).split()),
            "created": str(attrs.get("created", "")),
            "code": str(attrs.get("granular_code", "")),
            "code_of": str(attrs.get("granular_code_of", "")),
            "commit": str(attrs.get("granular_commit", ""))}


def _parameters(attrs):
    try:
        return json.loads(attrs.get("parameters", "{}"))
    except (TypeError, ValueError):
        return {"unparsed": attrs.get("parameters")}


def _skipped(name):
    return name.startswith(".") or name.endswith(".tmp")


def _files(results_dir):
    for folder, dirs, names in os.walk(results_dir):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        for name in sorted(names):
            if name.endswith(".nc") and not _skipped(name):
                yield os.path.join(folder, name)


def _rel(path, results_dir):
    return os.path.relpath(path, results_dir).replace(os.sep, "/")


def _scan(results_dir, errors=None):
    """``[(row, attrs)]`` of every dataset under ``results_dir``, sorted by path."""
    results_dir = os.fspath(results_dir)
    if not os.path.isdir(results_dir):
        raise DatasetError(f"{results_dir}: no such results folder")
    found = []
    for path in _files(results_dir):
        rel = _rel(path, results_dir)
        try:
            attrs = _attrs(path)
        except DatasetError as err:
            log.warning("catalog: skipped %s", err)
            if errors is not None:
                errors.append((rel, str(err)))
            continue
        found.append((_row(attrs, rel), attrs))
    found.sort(key=lambda ra: ra[0]["path"])
    return found


def build(results_dir, errors=None):
    """Rows (dicts of :data:`COLUMNS`) of every dataset under ``results_dir``, sorted by path.

    Unreadable or foreign ``.nc`` files are skipped with a warning; pass a list as ``errors``
    to receive ``(path, message)`` for each of them."""
    return [row for row, _ in _scan(results_dir, errors)]


def to_csv(rows):
    """The CSV text of ``rows`` (header :data:`COLUMNS`, ``\\n`` line ends)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for row in sorted(rows, key=lambda r: r["path"]):
        w.writerow(row)
    return buf.getvalue()


def read(csv_path):
    """The rows of a catalog CSV file."""
    with open(csv_path, newline="") as f:
        return [dict(r) for r in csv.DictReader(f)]


def write(results_dir, out_csv=None, errors=None):
    """Scan ``results_dir`` and write its catalog to ``out_csv`` (default
    ``results_dir/catalog.csv``) atomically, rows sorted by path. Returns the rows."""
    rows = build(results_dir, errors)
    out_csv = os.fspath(out_csv or os.path.join(results_dir, CATALOG_NAME))
    with atomic_path(out_csv) as tmp, open(tmp, "w", newline="") as f:
        f.write(to_csv(rows))
    return rows


def find_results_dir(path):
    """The nearest folder above ``path`` holding a ``catalog.csv``, else the file's
    grandparent folder (``results/{scene}/file.nc`` -> ``results``)."""
    here = os.path.dirname(os.path.abspath(path))
    folder = here
    while True:
        if os.path.isfile(os.path.join(folder, CATALOG_NAME)):
            return folder
        up = os.path.dirname(folder)
        if up == folder:
            return os.path.dirname(here)
        folder = up


def _missing(pid):
    return {"dataset_id": pid, "path": None, "stage": None, "scene": None, "parents": "",
            "created": None, "code": "", "code_of": "", "commit": "", "missing": True}


def _figure_attrs(path):
    """A figure's text chunks as dataset-like attributes: its code, and as ``parents`` the
    ids of the datasets it draws (its ``Source``: ``granular X; datasets id id ...``)."""
    from PIL import Image
    try:
        with Image.open(path) as im:
            text = dict(im.text)
    except Exception as exc:    # PIL raises several types for damaged files
        raise DatasetError(f"{path}: not a readable PNG figure: {exc}") from None
    if not str(text.get("Software", "")).startswith("granular"):
        raise DatasetError(f"{path}: a PNG, but not drawn by granular")
    source = str(text.get("Source", ""))
    ids = source.partition("datasets")[2].split()
    return {"dataset_id": "-", "granular_stage": "figure", "parents": " ".join(ids),
            **{k: v for k, v in text.items() if k.startswith("granular_")}}


def stale(rows, installed):
    """The rows whose recorded code is not the installed one: ``installed(code_of)`` gives
    the installed fingerprint of that code (None when it names no code known now). A row
    with no recorded code is stale as well: its code is unknown."""
    out = []
    for row in rows:
        now = installed(row["code_of"]) if row.get("code_of") else None
        if not row.get("code") or now != row["code"]:
            out.append(dict(row, installed=now or ""))
    return out


def lineage(path, results_dir=None):
    """The chain of datasets ``path`` was made from: ``[(row, parameters)]``, the file first,
    then its parents, their parents and so on back to the roots (breadth first; each
    dataset once).

    Parents are looked up by ``dataset_id`` among the datasets under ``results_dir`` (default:
    :func:`find_results_dir`); when several files have the id, the one in the child's folder,
    else in its scene, else the first by path, is taken. Rows carry ``missing``: a parent id
    found nowhere gives ``(row with missing=True, path None, None)`` instead of raising.
    ``path`` itself must be a granular dataset or figure (else :class:`DatasetError`)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise DatasetError(f"{path}: no such file")
    results_dir = os.fspath(results_dir) if results_dir is not None else find_results_dir(path)
    attrs = _figure_attrs(path) if path.lower().endswith(".png") else _attrs(path)
    inside = not os.path.relpath(os.path.abspath(path),
                                 os.path.abspath(results_dir)).startswith("..")
    rel = _rel(path, results_dir) if inside else os.path.abspath(path)
    start = dict(_row(attrs, rel), missing=False)
    if not inside:
        start["scene"] = ""
    by_id = {}
    for row, a in _scan(results_dir):
        by_id.setdefault(row["dataset_id"], []).append((row, a))

    def pick(pid, child):
        cands = by_id.get(pid)
        if not cands:
            return None
        folder = child["path"].rpartition("/")[0] if child["path"] else None
        for row, a in cands:
            if folder is not None and row["path"].rpartition("/")[0] == folder:
                return row, a
        for row, a in cands:
            if child["scene"] and row["scene"] == child["scene"]:
                return row, a
        return cands[0]

    chain = [(start, _parameters(attrs))]
    seen = {start["dataset_id"]}
    queue = [start]
    while queue:
        child = queue.pop(0)
        for pid in child["parents"].split():
            if pid in seen:
                continue
            seen.add(pid)
            hit = pick(pid, child)
            if hit is None:
                chain.append((_missing(pid), None))
                continue
            row = dict(hit[0], missing=False)
            chain.append((row, _parameters(hit[1])))
            queue.append(row)
    return chain


def _json(value, indent=2, level=0, width=88):
    """Pretty JSON: the top object one key a line; a nested object of plain values, or a
    list, on one line when it fits ``width``, else one item a line."""
    flat = json.dumps(value, sort_keys=True, default=str)
    pad, inner = " " * (indent * level), " " * (indent * (level + 1))
    fits = len(flat) + len(inner) <= width
    if isinstance(value, dict) and value and (
            level == 0 or not fits or any(isinstance(v, dict) for v in value.values())):
        items = []
        for k, v in sorted(value.items()):
            key = json.dumps(str(k))
            items.append(f"{inner}{key}: {_json(v, indent, level + 1, width - len(key) - 2)}")
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list) and value and not fits:
        items = [inner + _json(v, indent, level + 1, width) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return flat


def format_lineage(chain, indent="    "):
    """Text of a :func:`lineage` chain: per dataset its stage, path, id, created, code
    fingerprint (and which code), commit, parents and parameters (pretty JSON)."""
    lines = []
    for k, (row, params) in enumerate(chain):
        if row.get("missing"):
            lines.append(f"[{k}] MISSING  dataset {row['dataset_id']}: not found in the "
                         f"results folder")
            continue
        lines.append(f"[{k}] {row['stage']}  {row['path']}")
        lines.append(f"{indent}id          {row['dataset_id']}")
        lines.append(f"{indent}created     {row['created'] or '-'}")
        lines.append(f"{indent}code        {row.get('code') or '(none recorded)'}"
                     + (f"  ({row['code_of']})" if row.get("code_of") else ""))
        lines.append(f"{indent}commit      {row.get('commit') or '(none recorded)'}")
        lines.append(f"{indent}parents     {row['parents'] or '(none)'}")
        lines.append(f"{indent}parameters")
        lines.append(indent + "  " + _json(params).replace("\n", "\n" + indent + "  "))
    return "\n".join(lines)


def format_table(rows, columns=("path", "stage", "dataset_id", "parents", "created")):
    """``rows`` as an aligned text table with a header line."""
    cells = [list(columns)] + [[str(r.get(c) or "") for c in columns] for r in rows]
    widths = [max(len(line[k]) for line in cells) for k in range(len(columns))]
    out = ["  ".join(v.ljust(w) for v, w in zip(line, widths)).rstrip() for line in cells]
    out.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(out)
