"""The Snakemake workflow: the smoke run end to end, the DAG, reruns, config errors,
reproducibility."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

ROOT = Path(__file__).resolve().parents[2]
ATTRS = ("Conventions", "title", "granular_version", "dataset_id", "parents", "parameters",
         "created", "history", "granular_code", "granular_code_of")


def copy_workflow(dest):
    """A copy of the workflow (Snakefile, workflow/, config/ and the local run's profile,
    profiles/) in ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy(ROOT / "Snakefile", dest / "Snakefile")
    for d in ("workflow", "config", "profiles"):
        shutil.copytree(ROOT / d, dest / d, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def snakemake(cwd, *args, check=True):
    proc = subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


def job_counts(cwd, *args):
    """Rule -> job count of a dry run."""
    out = snakemake(cwd, "-n", *args).stdout
    table = out[out.index("Job stats:"):]
    counts = {}
    for line in table.splitlines()[3:]:
        m = re.match(r"^(\S+)\s+(\d+)$", line.strip())
        if not m:
            break
        if m.group(1) != "total":
            counts[m.group(1)] = int(m.group(2))
    return counts


@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    """The smoke config run in full, and its frictional scene alone again in a separate copy
    of the workflow (for reproducibility; the full second run would only repeat the same)."""
    a = copy_workflow(tmp_path_factory.mktemp("a"))
    snakemake(a, "-c", "2", "--configfile", "config/smoke.yaml")
    b = copy_workflow(tmp_path_factory.mktemp("b"))
    (b / "config" / "smoke_one.yaml").write_text(
        yaml.safe_dump({"run": ["smoke_mu0.3"], "run_sweeps": [], "studies": {"enabled": False}}))
    snakemake(b, "-c", "2", "--configfile", "config/smoke.yaml", "config/smoke_one.yaml")
    return a, b


def smoke_config():
    with open(ROOT / "config" / "config.yaml") as fh:
        base = yaml.safe_load(fh)
    with open(ROOT / "config" / "smoke.yaml") as fh:
        smoke = yaml.safe_load(fh)
    return base, smoke


def test_smoke_run_produces_every_target_as_contract_datasets(smoke_runs):
    """Every target of the smoke run exists; every netCDF file has the contract's global
    attributes, units and long names on every variable, and parents that exist."""
    wd = smoke_runs[0]
    res = wd / "results" / "smoke"
    _, smoke = smoke_config()
    for scene in smoke["run"]:
        for f in ("initial.nc", "settled.nc", "compaction.nc", "spheres.nc", "field.nc",
                  "settled.vtp", "final.vtp", "figures/fig2_settling.png",
                  "figures/fig3-6_assembly.png", "figures/fig4-7_reactions.png",
                  "figures/fig5-8_stresses.png", "figures/fig9_sigma33.png",
                  "figures/fig10_sigma1.png"):
            assert (res / scene / f).stat().st_size > 0, f"{scene}/{f}"
    for f in ("stress_vs_N.png", "walls_vs_mu.png", "solid_fraction_vs_mu.png", "summary.nc"):
        assert (res / "sweeps" / "smoke" / f).stat().st_size > 0
    for f in ("tables/stress_tensors.csv", "tables/stress_tensors.md",
              "tables/stress_tensors.png", "tables/stress_ensemble.nc", "catalog.csv",
              "studies/sensitivity.nc", "studies/sensitivity.md", "studies/sensitivity.png",
              "studies/janssen.nc", "studies/janssen.md", "studies/janssen.png"):
        assert (res / f).stat().st_size > 0
    for scene in smoke["run"]:         # the ensembles' other members
        seeds = smoke["scenes"][scene]["seeds"]
        assert seeds >= 2
        for seed in range(2, seeds + 1):
            assert (res / "ensembles" / scene / f"s{seed}" / "compaction.nc").exists()
    with xr.open_dataset(res / "tables" / "stress_ensemble.nc") as ens:
        assert list(ens["scene"].values) == smoke["run"]
        assert int(ens["members"].max()) == smoke["scenes"][smoke["run"][0]]["seeds"]
        assert np.isfinite(ens["eq1_zz"].values).all()
    files = sorted(res.rglob("*.nc"))
    ids = {}
    for f in files:
        with xr.open_dataset(f) as ds:
            for a in ATTRS:
                assert a in ds.attrs, (f, a)
            json.loads(ds.attrs["parameters"])
            ids[ds.attrs["dataset_id"]] = ds.attrs["parents"].split()
            for name, v in ds.variables.items():
                if v.dtype.kind in "USO":      # labels carry no units
                    continue
                assert "units" in v.attrs and "long_name" in v.attrs, (f.name, name)
    for parents in ids.values():
        assert set(parents) <= set(ids)
    from granular.io.provenance import commit
    from granular.pipeline.params import stage_code
    for f in files:                    # made by the installed code, in this checkout
        with xr.open_dataset(f) as ds:
            code = stage_code(ds.attrs["granular_code_of"])
            assert ds.attrs["granular_code"] == code.fingerprint, f
            assert ds.attrs.get("granular_commit") == commit(), f
    with xr.open_dataset(res / smoke["run"][1] / "compaction.nc") as ds:
        assert set(ds["stress_eq1"].dims) == {"time", "i", "j"}
        assert ds["wall_force"].dims == ("time", "wall", "i")
        assert list(ds["wall"].values) == ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"]
    with xr.open_dataset(res / smoke["run"][1] / "field.nc") as ds:
        assert ds["stress"].dims == ("x", "y", "z", "i", "j")
        assert ds["principal_direction"].dims == ("x", "y", "z", "i", "principal")
    catalog = (res / "catalog.csv").read_text().splitlines()
    assert len(catalog) == len(files) + 1


def test_two_smoke_runs_give_identical_data(smoke_runs):
    """The same config reproduces the same data values bit for bit (attributes aside): every
    dataset of the second run (the studies' measured run times left out) equals the first
    run's, ids included."""
    a, b = (wd / "results" / "smoke" for wd in smoke_runs)
    files = sorted(p.relative_to(b) for p in b.rglob("*.nc"))
    assert len([f for f in files if f.parts[0] == "smoke_mu0.3"]) == 5
    assert len([f for f in files if f.parts[0] == "ensembles"]) > 0
    # the table gathers the run's scenes: one here, two in the first run
    files = [f for f in files if f.parts[0] != "tables"]
    for rel in files:
        with xr.open_dataset(a / rel) as x, xr.open_dataset(b / rel) as y:
            xr.testing.assert_equal(x, y)
            assert x.attrs["dataset_id"] == y.attrs["dataset_id"]


def test_the_cores_a_job_is_given_leave_its_dataset(smoke_runs, tmp_path):
    """`--set-threads settle=2 compact=2` gives those jobs two cores, but their kernels keep
    the blocks of the scene's plan (one for the smoke scenes): the datasets are the default
    run's."""
    wd = copy_workflow(tmp_path)
    target = "results/smoke/smoke_mu0.3/compaction.nc"
    snakemake(wd, target, "-c", "2", "--configfile", "config/smoke.yaml",
              "--set-threads", "settle=2", "compact=2")
    for name in ("settled.nc", "compaction.nc"):
        with xr.open_dataset(wd / "results/smoke/smoke_mu0.3" / name) as two, \
                xr.open_dataset(smoke_runs[0] / "results/smoke/smoke_mu0.3" / name) as one:
            assert int(two.attrs["kernel_threads"]) == int(one.attrs["kernel_threads"]) == 1
            xr.testing.assert_equal(two, one)


def test_report_collects_the_figures(smoke_runs, tmp_path):
    """`snakemake --report` builds a self-contained HTML report of the finished smoke run."""
    wd = smoke_runs[0]
    out = tmp_path / "report.html"
    snakemake(wd, "--report", str(out), "--configfile", "config/smoke.yaml")
    assert "error_vs_runtime.png" in out.read_text(errors="replace")
    text = out.read_text(errors="replace")
    assert out.stat().st_size > 100_000
    for name in ("fig5-8_stresses.png", "fig9_sigma33.png", "stress_tensors.csv"):
        assert name in text


def planned(wd, env=None, *args):
    """``[(rule, output)]`` of the jobs a dry run of the smoke config plans (with ``env``:
    e.g. another copy of the package on PYTHONPATH)."""
    proc = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--configfile",
                           "config/smoke.yaml", *args], cwd=wd, env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout, re.findall(r"rule (\w+):\n(?:    .*\n)*?    output: (\S+)", proc.stdout)


def edited_package(tmp_path, relative, old, new):
    """An environment whose PYTHONPATH puts a copy of the package first, ``relative`` (a
    file of it) edited: ``old`` replaced by ``new``."""
    import os

    import granular
    src = Path(granular.__file__).resolve().parent
    copy = tmp_path / "pkg" / "granular"
    shutil.copytree(src, copy, ignore=shutil.ignore_patterns("__pycache__"))
    path = copy / relative
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    return dict(os.environ, PYTHONPATH=str(copy.parent))


def test_an_unchanged_tree_plans_nothing(smoke_runs):
    """After the run, a dry run of the same config with the same code has nothing to do."""
    out, jobs = planned(smoke_runs[0])
    assert jobs == [] and "Nothing to be done" in out


def test_a_change_to_a_stress_function_reruns_the_analysis_not_the_settling(smoke_runs,
                                                                             tmp_path):
    """Eq. 1's per-particle moments changed by one line: the stages that compute with them
    (compaction, spheres, field, the sweep summary, the table, the figures drawn from those)
    are planned again, generation and settling are not."""
    env = edited_package(tmp_path, "analysis/stress.py", "    j = second[pair]\n",
                         "    j = second[pair] + 0\n")
    out, jobs = planned(smoke_runs[0], env)
    rules = {r for r, _ in jobs}
    assert {"compact", "spheres", "field", "figure", "stress_table", "sweep_summary"} <= rules
    assert not rules & {"generate", "settle"}
    assert "Params have changed since last execution" in out
    drawn = {Path(p).stem for r, p in jobs if r == "figure"}
    assert drawn == {"fig4-7_reactions", "fig5-8_stresses", "fig9_sigma33", "fig10_sigma1"}


def test_a_change_to_a_figure_reruns_that_figure_only(smoke_runs, tmp_path):
    env = edited_package(tmp_path, "plots/paper.py", 'ax.set_ylabel("force (N)")',
                         'ax.set_ylabel("force in N")')
    _, jobs = planned(smoke_runs[0], env)
    _, smoke = smoke_config()
    assert {(r, p) for r, p in jobs if r != "all"} == {
        ("figure", f"results/smoke/{s}/figures/fig4-7_reactions.png") for s in smoke["run"]}


def test_changing_one_compaction_parameter_reruns_only_compaction_and_after(smoke_runs,
                                                                              tmp_path):
    """Changing compact.duration of one scene marks its compaction and what depends on it as
    out of date: the compactions of its seeds and of its sensitivity variants, and nothing
    upstream or in the other scene."""
    wd = smoke_runs[0]
    _, smoke = smoke_config()
    scene = smoke["run"][0]
    smoke["scenes"][scene]["scene"]["compact"]["duration"] = 0.07
    changed = wd / "config" / "smoke_changed.yaml"
    changed.write_text(yaml.safe_dump(smoke))
    out = snakemake(wd, "-n", "--configfile", "config/smoke_changed.yaml").stdout
    jobs = re.findall(r"rule (\w+):\n(?:    .*\n)*?    output: (\S+)", out)
    # {scene}/..., ensembles/{scene}/s2/..., studies/sensitivity/{variant}/{scene}/s1/...
    rerun = {(rule, next(p for p in Path(path).parts if p in smoke["scenes"]), path)
             for rule, path in jobs if any(p in smoke["scenes"] for p in Path(path).parts)}
    rules = {r for r, _, _ in rerun}
    compacted = {path for r, _, path in rerun if r == "compact"}
    root = smoke["results"]
    assert f"{root}/{scene}/compaction.nc" in compacted
    assert {f"{root}/ensembles/{scene}/s{k}/compaction.nc"
            for k in range(2, smoke["scenes"][scene]["seeds"] + 1)} <= compacted
    assert not rules & {"generate", "settle", "spheres", "field"}
    assert {s for r, s, _ in rerun if r in ("compact", "figure")} == {scene}
    drawn = {Path(path).stem for rule, path in jobs if rule == "figure"}
    assert drawn == {"fig4-7_reactions", "fig5-8_stresses"}     # the compaction's figures


def test_dry_run_of_default_config_lists_expected_jobs(tmp_path):
    """The default config's DAG: one settle/compact per distinct scene (each paper scene's
    ensemble, the sweep cases that are not one of its members, the sensitivity variants,
    the box fit's boxes that are not the scenes' or a sensitivity variant's), a generate
    only for the scenes that list `initial` (a settle generates its particles), the
    analysis and the figures of each paper scene, one summary and figure job per sweep."""
    wd = copy_workflow(tmp_path)
    base, _ = smoke_config()
    counts = job_counts(wd)
    figures = yaml.safe_load((ROOT / "workflow" / "data" / "figures.yaml").read_text())
    run = base["run"]
    members = {n: base["scenes"][n]["seeds"] for n in run}
    seeds = members["paper_mu0"]
    assert set(members.values()) == {seeds} and seeds >= 8
    sweeps = [base["sweeps"][k] for k in base["run_sweeps"]]
    n_cases = sum(len(s["friction"]) * len(s["count"]) * len(s["seeds"]) for s in sweeps)
    # a sweep case of the base count whose friction and seed are a paper scene's member is
    # that member: made once, in the ensemble's folder
    frictions = {base["scenes"][n]["scene"]["contact"]["friction"] for n in run}
    count = base["base"]["particles"]["count"]
    shared = sum(1 for s in sweeps for mu in s["friction"] for n in s["count"]
                 for sd in s["seeds"] if n == count and mu in frictions and 1 <= sd <= seeds)
    assert shared == 6
    sens = base["studies"]["sensitivity"]
    runs = len(run) * sens["seeds"]
    kinds = [set(v["scene"]) for v in sens["variants"]]
    assert all(k in ({"box"}, {"settle"}) for k in kinds)
    resettled = len(kinds) * runs
    # the engines study: each engine settles and compacts the first seeds of each table
    # scene, from their members' grids (Verlet: nothing else to share)
    engines = base["studies"].get("engines", {})
    engine_runs = (1 + len(engines.get("ranks", [1]))) * len(run) * engines.get("seeds", 4)
    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
    studies = schema["properties"]["studies"]["properties"]
    # the wall-share study: each variant of the tangential law runs the first seeds of each
    # frictional table scene (the law is a contact key: it generates its grid again)
    wall = {k: base["studies"].get("wall_share", {}).get(k, studies["wall_share"]["properties"]
                                                          [k]["default"])
            for k in ("variants", "seeds")}
    frictional = sum(1 for n in run if base["scenes"][n]["scene"]["contact"]["friction"] > 0)
    wall_runs = len(wall["variants"]) * frictional * wall["seeds"]
    # the box fit: each box that is neither the scenes' own nor a sensitivity box generates,
    # settles and compacts the first seeds of each table scene
    fit = {k: base["studies"].get("box_fit", {}).get(k, studies["box_fit"]["properties"][k]
                                                      ["default"]) for k in ("boxes", "seeds")}
    known = [base["base"]["box"]["upper"][:2]] + [v["scene"]["box"]["upper"][:2]
                                                  for v in sens["variants"] if "box" in v["scene"]]
    new_boxes = [b for b in fit["boxes"] if b not in known]
    assert len(new_boxes) == 4
    box_runs = len(new_boxes) * len(run) * fit["seeds"]
    made = sum(members.values()) + n_cases - shared + box_runs
    expected = {"generate": sum("initial" in base["scenes"][n]["outputs"] for n in run),
                "settle": made + resettled + engine_runs + wall_runs,
                "compact": made + resettled + engine_runs + wall_runs, "spheres": len(run),
                "field": len(run),
                "figure": len(figures) * len(run), "vtp": len(run),
                "sweep_summary": len(sweeps), "sweep_figures": len(sweeps),
                "paper_reference": 1, "stress_table": 1, "catalog": 1, "all": 1,
                "study_analytic": 1, "study_compaction": 1, "study_error_vs_runtime": 1,
                "study_stability_cases": 1, "study_deep_column": 1, "study_stability": 1,
                "study_sensitivity": 1, "study_engines": 1, "study_box_fit": 1,
                "structure": sum(members.values()), "study_structure": 1,
                "study_wall_share": 1,
                "study_janssen_columns": len(base["studies"]["janssen"]["wall_friction"]),
                "study_janssen": 1}
    assert counts == expected


def test_the_figure_table_names_real_figures_and_inputs():
    """Every row of workflow/data/figures.yaml draws with a figure function of
    granular.plots.paper from a dataset a scene makes, with a caption, and the paper's
    Figs. 2-10 are all there."""
    from granular.plots import paper
    figures = yaml.safe_load((ROOT / "workflow" / "data" / "figures.yaml").read_text())
    for name, row in figures.items():
        assert set(row) == {"input", "function", "caption"}, name
        assert callable(getattr(paper, row["function"])), name
        assert row["input"] in ("initial", "settled", "compaction", "spheres", "field"), name
        assert len(row["caption"]) > 40, name
    numbers = {int(n) for name in figures for n in re.findall(r"\d+", name.split("_")[0])}
    assert numbers == set(range(2, 11))


def test_scene_outputs_limit_the_dag(tmp_path):
    """A scene that wants only its compaction gets no analysis, figure or ParaView jobs."""
    wd = copy_workflow(tmp_path)
    cfg = {"scenes": {"only": {"scene": {"contact": {"friction": 0.3}},
                               "outputs": ["compaction"]}},
           "run": ["only"], "run_sweeps": [], "studies": {"enabled": False}}
    (wd / "config" / "only.yaml").write_text(yaml.safe_dump(cfg))
    counts = job_counts(wd, "--configfile", "config/only.yaml")
    assert counts == {"settle": 1, "compact": 1, "catalog": 1, "all": 1}


@pytest.mark.parametrize("override, key", [
    ({"base": {"material": {"youngs_modulu": 1.0e6}}}, "youngs_modulu"),
    ({"scenes": {"paper_mu0": {"scene": {"contact": {"friction": -0.1}}}}}, "friction"),
    ({"sweeps": {"default": {"friction": ["a"], "count": [10]}}}, "friction"),
    ({"analysis": {"spheres": {"radius": "big"}}}, "radius"),
    ({"run": ["no_such_scene"]}, "run"),
])
def test_wrong_config_fails_before_any_job_naming_the_key(tmp_path, override, key):
    """An unknown key, a wrong type or mu < 0 stops the workflow before any job, and the
    message names the key."""
    wd = copy_workflow(tmp_path)
    (wd / "config" / "bad.yaml").write_text(yaml.safe_dump(override))
    proc = snakemake(wd, "-c", "1", "--configfile", "config/bad.yaml", check=False)
    assert proc.returncode != 0
    assert key in proc.stdout + proc.stderr
    assert not (wd / "results").exists()
