"""Tests for granular.io.catalog and the ``catalog``/``lineage``/``vtp`` subcommands: a results tree
made by the real stages (generate -> settle -> compact), its rows and CSV, the lineage of
compaction.nc back to the generated particles with every stage's parameters, missing parents,
skipped files, and one-line errors with exit status 2."""

import csv
import json
import os
import shutil

import pytest
import xarray as xr

from granular import cli
from granular.io import catalog
from granular.model.scene import Scene
from granular.pipeline import simulation
from granular.pipeline.params import parameters

import scenes

# 12 frictional spheres in 3 layers of 2 x 2 cells: the whole chain runs in about a second.
TINY = scenes.tiny("sceneA")
FILES = ("initial.nc", "settled.nc", "compaction.nc")


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A results tree ``results/sceneA/{initial,settled,compaction}.nc`` from the stages; returns
    (scene, folder of the pristine tree, {file name: dataset id})."""
    results = tmp_path_factory.mktemp("made") / "results"
    scene = Scene.from_mapping(TINY)
    a = results / "sceneA"
    ids = {"initial.nc": simulation.run_generate(scene, a / "initial.nc")}
    ids["settled.nc"] = simulation.run_settle(scene, a / "settled.nc", initial=a / "initial.nc")
    ids["compaction.nc"] = simulation.run_compact(scene, a / "settled.nc", a / "compaction.nc")
    return scene, results, ids


@pytest.fixture
def results(made, tmp_path):
    """A fresh copy of the tree for one test (tests add and delete files)."""
    dst = tmp_path / "results"
    shutil.copytree(made[1], dst)
    return dst


pytestmark = pytest.mark.usefixtures("restore_logger")   # cli.main adds log handlers


def jsonable(p):
    return json.loads(json.dumps(p, sort_keys=True, default=str))


def test_build_rows(made, results):
    _, _, ids = made
    rows = catalog.build(results)
    assert [r["path"] for r in rows] == sorted(f"sceneA/{f}" for f in FILES)
    by = {r["path"].split("/")[1]: r for r in rows}
    assert {f: by[f]["dataset_id"] for f in FILES} == ids
    assert [by[f]["stage"] for f in FILES] == ["generate", "settle", "compact"]
    assert {r["scene"] for r in rows} == {"sceneA"}
    assert by["initial.nc"]["parents"] == ""
    assert by["settled.nc"]["parents"] == ids["initial.nc"]
    assert by["compaction.nc"]["parents"] == ids["settled.nc"]
    assert all(r["created"] and tuple(r) == catalog.COLUMNS for r in rows)


def test_build_skips_and_reports(results):
    (results / "sceneA" / "broken.nc").write_bytes(b"CDF\x01 truncated")
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(results / "foreign.nc")
    shutil.copy(results / "sceneA" / "initial.nc", results / "sceneA" / ".initial.nc.x.tmp")
    shutil.copy(results / "sceneA" / "initial.nc", results / "sceneA" / "partial.nc.tmp")
    (results / ".hidden").mkdir()
    shutil.copy(results / "sceneA" / "initial.nc", results / ".hidden" / "initial.nc")
    shutil.copy(results / "sceneA" / "initial.nc", results / "top.nc")
    errors = []
    rows = catalog.build(results, errors)
    assert [r["path"] for r in rows] == sorted(["top.nc"] + [f"sceneA/{f}" for f in FILES])
    assert [r["scene"] for r in rows if r["path"] == "top.nc"] == [""]
    assert sorted(p for p, _ in errors) == ["foreign.nc", "sceneA/broken.nc"]
    assert all(str(results) in m for _, m in errors)


def test_write_csv_sorted_atomic_deterministic(results):
    rows = catalog.write(results)
    out = results / "catalog.csv"
    with open(out, newline="") as f:
        got = list(csv.DictReader(f))
    assert got == rows == catalog.read(out)
    assert list(got[0]) == list(catalog.COLUMNS)
    assert [r["path"] for r in got] == sorted(r["path"] for r in got)
    first = out.read_bytes()
    catalog.write(results)
    assert out.read_bytes() == first
    assert sorted(os.listdir(results)) == ["catalog.csv", "sceneA"]     # no temporary left
    catalog.write(results, results / "other" / "cat.csv")
    assert (results / "other" / "cat.csv").read_bytes() == first


def test_lineage_of_compaction(made, results):
    scene, _, ids = made
    chain = catalog.lineage(results / "sceneA" / "compaction.nc")
    assert [r["stage"] for r, _ in chain] == ["compact", "settle", "generate"]
    assert [r["dataset_id"] for r, _ in chain] == [ids[f] for f in reversed(FILES)]
    assert [r["path"] for r, _ in chain] == [f"sceneA/{f}" for f in reversed(FILES)]
    assert not any(r["missing"] for r, _ in chain)
    for (_row, params), stage in zip(chain, ["compact", "settle", "generate"]):
        assert params == jsonable(parameters(scene, stage))
    text = catalog.format_lineage(chain)
    for f in FILES:
        assert ids[f] in text
    assert '"friction": 0.3' in text


def test_results_dir_default(results, tmp_path):
    f = results / "sceneA" / "compaction.nc"
    assert catalog.find_results_dir(f) == str(results)                 # grandparent
    deep = results / "sceneA" / "sub" / "compaction.nc"
    deep.parent.mkdir()
    shutil.copy(f, deep)
    assert catalog.find_results_dir(deep) == str(results / "sceneA")
    catalog.write(results)
    assert catalog.find_results_dir(deep) == str(results)                # has catalog.csv
    assert [r["stage"] for r, _ in catalog.lineage(deep)] == ["compact", "settle", "generate"]


def test_missing_parent_is_reported(made, results):
    _, _, ids = made
    os.remove(results / "sceneA" / "initial.nc")
    chain = catalog.lineage(results / "sceneA" / "compaction.nc")
    assert [r["stage"] for r, _ in chain] == ["compact", "settle", None]
    last, params = chain[-1]
    assert last["missing"] and last["dataset_id"] == ids["initial.nc"] and params is None
    assert f"MISSING  dataset {ids['initial.nc']}" in catalog.format_lineage(chain)


def test_parent_in_own_scene_preferred(results):
    """Two scenes share ids (same generate parameters): each chain stays in its own scene."""
    shutil.copytree(results / "sceneA", results / "sceneB")
    chain = catalog.lineage(results / "sceneB" / "compaction.nc")
    assert [r["path"] for r, _ in chain] == [f"sceneB/{f}" for f in reversed(FILES)]
    assert len(catalog.build(results)) == 6


def test_cli_catalog(made, results, capsys):
    _, _, ids = made
    assert cli.main(["catalog", "--results", str(results)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].split() == ["path", "stage", "dataset_id", "parents", "created"]
    for f in FILES:
        assert ids[f] in out and f"sceneA/{f}" in out
    column = lines[0].index("dataset_id")                     # aligned: ids under the header
    for f in FILES:
        line = next(x for x in lines if x.startswith(f"sceneA/{f}"))
        assert line.index(ids[f]) == column
    assert not (results / "catalog.csv").exists()
    assert cli.main(["catalog", "--results", str(results), "--write"]) == 0
    assert {r["dataset_id"] for r in catalog.read(results / "catalog.csv")} == set(ids.values())


def test_cli_lineage(made, results, capsys):
    _, _, ids = made
    assert cli.main(["lineage", str(results / "sceneA" / "compaction.nc")]) == 0
    out = capsys.readouterr().out
    pos = [out.index(ids[f]) for f in reversed(FILES)]
    assert pos == sorted(pos)
    for stage in ("compact", "settle", "generate"):
        assert f"] {stage}  sceneA/" in out
    assert '"duration": 0.05' in out and '"seed"' in out
    assert cli.main(["lineage", str(results / "sceneA" / "settled.nc"),
                     "--results", str(results)]) == 0
    assert ids["compaction.nc"] not in capsys.readouterr().out


def test_cli_vtp(results, capsys):
    out = results / "c.vtp"
    assert cli.main(["vtp", str(results / "sceneA" / "compaction.nc"), str(out),
                     "--walls", str(results / "w.vtp")]) == 0
    assert out.stat().st_size > 0 and (results / "w.vtp").exists()
    assert "12 particles" in capsys.readouterr().err


def test_cli_errors_exit_2(results, capsys):
    bad = results / "bad.nc"
    bad.write_text("not netcdf")
    cases = [["lineage", str(bad)], ["lineage", str(results / "nope.nc")],
             ["vtp", str(bad), str(results / "x.vtp")],
             ["vtp", str(results / "nope.nc"), str(results / "x.vtp")],
             ["catalog", "--results", str(results / "nowhere")]]
    for argv in cases:
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "ERROR" in err[0] and "Traceback" not in err[0], (argv, err)
    assert not (results / "x.vtp").exists()
