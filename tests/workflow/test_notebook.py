"""Tests for notebooks/explore.ipynb: it is committed clean (valid nbformat 4, no outputs, a
``parameters`` cell) and runs top to bottom with nbclient on a tiny scene's outputs made by the
real stages (generate, settle, compact, spheres, field), its figure cells drawing images."""

import json
from pathlib import Path

import nbformat
import pytest
from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel
from nbclient import NotebookClient

from granular.model.scene import Scene
from granular.pipeline import postprocess, simulation

import scenes

NOTEBOOK = Path(__file__).resolve().parents[2] / "notebooks" / "explore.ipynb"
SCENE = "tinyscene"
TINY = scenes.tiny(SCENE)


def tagged(nb, tag):
    return [c for c in nb.cells if tag in c.get("metadata", {}).get("tags", [])]


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """``results/tinyscene/`` with the five stage files; returns (results folder, ids)."""
    results = tmp_path_factory.mktemp("nb") / "results"
    d = results / SCENE
    scene = Scene.from_mapping(TINY)
    ids = {"initial": simulation.run_generate(scene, d / "initial.nc")}
    ids["settled"] = simulation.run_settle(scene, d / "settled.nc", initial=d / "initial.nc")
    ids["compaction"] = simulation.run_compact(scene, d / "settled.nc", d / "compaction.nc")
    ids["spheres"] = postprocess.run_spheres(d / "compaction.nc", d / "spheres.nc",
                                        spacing=0.1, radius=0.1)
    ids["field"] = postprocess.run_field(d / "spheres.nc", d / "field.nc", spacing=0.05)
    return results, ids


@pytest.fixture
def kernel_name(tmp_path, monkeypatch):
    """``python3``, registered for this interpreter in a temporary JUPYTER_PATH when no such
    kernel spec is found."""
    try:
        KernelSpecManager().get_kernel_spec("python3")
    except NoSuchKernel:
        from ipykernel.kernelspec import install
        install(prefix=str(tmp_path / "jupyter"), kernel_name="python3")
        monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter" / "share" / "jupyter"))
    return "python3"


def test_committed_notebook_is_clean():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    assert nb.nbformat == 4
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.outputs == [] and c.execution_count is None for c in code)
    (params,) = tagged(nb, "parameters")
    assert 'RESULTS = "results"' in params.source and 'SCENE = "paper_mu0.3"' in params.source
    assert tagged(nb, "figure")
    assert sum(c.cell_type == "markdown" for c in nb.cells) >= 3


def test_notebook_runs_on_a_tiny_scene(results, kernel_name):
    folder, ids = results
    nb = nbformat.read(NOTEBOOK, as_version=4)
    (params,) = tagged(nb, "parameters")
    params.source = f"RESULTS = {json.dumps(str(folder))}\nSCENE = {json.dumps(SCENE)}"
    client = NotebookClient(nb, timeout=120, kernel_name=kernel_name,
                            resources={"metadata": {"path": str(NOTEBOOK.parents[1])}})
    client.execute()       # raises CellExecutionError naming the cell on any error
    for cell in tagged(nb, "figure"):
        images = [o for o in cell.outputs
                  if o.output_type == "display_data" and "image/png" in o.get("data", {})]
        assert len(images) == 1, cell.source
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.outputs if o.output_type == "stream")
    for name in ("compaction", "settled", "initial"):
        assert ids[name] in text                     # the lineage cell printed the chain
    assert "MISSING" not in text
    assert "stress_eq1" in text and "principal_stress" in text      # the units listings
    reprs = "".join(o.get("data", {}).get("text/plain", "") for c in nb.cells
                    if c.cell_type == "code" for o in c.outputs)
    assert reprs.count("<xarray.Dataset>") == 3                     # the dataset reprs
