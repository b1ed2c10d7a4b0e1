"""Code fingerprints (granular.io.provenance): each stage's follows exactly the definitions it
runs, ignores comments and docstrings, and datasets record it with the commit."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from granular import sources
from granular.io import datasets, provenance
from granular.pipeline.params import STAGE_CODE, stage_code

PACKAGE = Path(provenance.__file__).resolve().parents[1]


@pytest.fixture
def package(tmp_path):
    """A copy of the package's sources to edit (``tmp/granular``)."""
    copy = tmp_path / "granular"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    return copy


def fingerprints(root, keys=tuple(STAGE_CODE)):
    return {k: provenance.fingerprint(*STAGE_CODE[k], root=root) for k in keys}


def figure_fingerprints(root, functions=("reactions", "normal_stresses", "assembly",
                                         "sigma33_midsection")):
    return {f: provenance.fingerprint("granular.pipeline.figures:run_figure",
                                      f"granular.plots.paper:{f}", root=root)
            for f in functions}


def edit(path, old, new):
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def changed(before, after):
    return {k for k in before if before[k] != after[k]}


def test_the_copy_fingerprints_as_the_package():
    """The fingerprint depends on the sources, not on where they lie."""
    assert fingerprints(PACKAGE, ("settle", "spheres")) == {
        k: stage_code(k).fingerprint for k in ("settle", "spheres")}


def test_settling_does_not_run_the_stress_code_compaction_does():
    units = provenance.units(*STAGE_CODE["settle"])
    assert not any(m == "granular.analysis.stress" for m, _ in units)
    assert ("granular.engine.contact", "frictional_rows") in units
    assert ("granular.analysis.stress", "eq1") in provenance.units(*STAGE_CODE["compact"])


def test_a_change_to_a_stress_function_changes_the_stages_that_use_it(package):
    """particle_moments (Eq. 1 per particle) is used by the compaction's Eq. 1 and by the
    representative spheres: their fingerprints and those of the field, the sweep summary
    and the tables built on them change; generation and settling, which never call it, keep
    theirs, and so do the figures that do not draw from it."""
    before, figs = fingerprints(package), figure_fingerprints(package)
    edit(package / "analysis" / "stress.py", "    j = second[pair]\n",
         "    j = second[pair] + 0\n")
    after = fingerprints(package)
    assert {"compact", "spheres"} <= changed(before, after)
    assert not changed(before, after) & {"generate", "settle", "trajectory", "field",
                                         "paper-reference", "catalog"}
    assert changed(figs, figure_fingerprints(package)) == set()


def test_comments_docstrings_and_layout_change_nothing(package):
    before, figs = fingerprints(package), figure_fingerprints(package)
    path = package / "analysis" / "stress.py"
    edit(path, '''    """Per-particle sums''', '''    # a comment
    """Edited docstring. Per-particle sums''')
    edit(path, "    j = second[pair]\n", "    j = second[\n        pair ]   # layout\n")
    assert fingerprints(package) == before and figure_fingerprints(package) == figs


def test_a_change_to_one_figure_changes_that_figure_only(package):
    before, figs = fingerprints(package), figure_fingerprints(package)
    edit(package / "plots" / "paper.py", 'ax.set_ylabel("force (N)")',
         'ax.set_ylabel("force in N")')
    assert changed(figs, figure_fingerprints(package)) == {"reactions"}
    assert fingerprints(package) == before


def test_a_change_to_the_contact_law_changes_the_simulation_stages(package):
    before = fingerprints(package)
    edit(package / "engine" / "contact.py", "        return kn * np.sqrt(r_ij * h) * h",
         "        return kn * np.sqrt(r_ij * h) * h * 1.0")
    assert changed(before, fingerprints(package)) >= {"generate", "settle", "compact",
                                                      "trajectory", "study-analytic"}
    assert not changed(before, fingerprints(package)) & {"spheres", "field", "sweep-summary"}


def test_an_edit_to_the_stage_registry_changes_no_fingerprint_but_the_marker_matters(package):
    """The registry lists every stage: editing one stage's row there (the sections of its
    parameters, which the parameters record) changes no stage's code; without its
    FINGERPRINTED = False every stage would follow the whole table."""
    before = fingerprints(package)
    registry = package / "pipeline" / "registry.py"
    edit(registry, '("gravity", "integrator", "settle", "guard", "engine"),',
         '("gravity", "integrator", "settle", "guard", "engine", "compact"),')
    assert fingerprints(package) == before
    edit(registry, "FINGERPRINTED = False", "FINGERPRINTED = True")
    assert changed(before, fingerprints(package)) >= {"settle", "compact", "spheres"}


def _clear_caches():
    for f in (provenance._fingerprint, sources._digest, provenance._parsed):
        f.cache_clear()


def test_fingerprints_are_kept_on_disk_for_exactly_these_sources(package):
    """A process reads the fingerprints of its source tree from the store instead of parsing
    the sources; after an edit of any source the store of the old sources is not used (and
    is removed), whatever it holds."""
    entries = STAGE_CODE["settle"]
    true = provenance.fingerprint(*entries, root=package)
    stores = list((package / "__pycache__").glob("fingerprints-*.json"))
    assert len(stores) == 1
    table = json.loads(stores[0].read_text())
    assert table[" ".join(entries)] == true
    stores[0].write_text(json.dumps({" ".join(entries): "0" * 16}))
    _clear_caches()
    assert provenance.fingerprint(*entries, root=package) == "0" * 16     # read, not computed
    edit(package / "analysis" / "quantities.py", '"""', '"""Edited. ')   # a docstring only
    _clear_caches()
    assert provenance.fingerprint(*entries, root=package) == true
    assert [p.name for p in (package / "__pycache__").glob("fingerprints-*.json")] != \
        [stores[0].name]


def test_processes_starting_at_once_agree_and_leave_a_whole_store(package):
    """Four processes fingerprinting a fresh copy at once: the same fingerprints as this
    process, and a store that parses."""
    keys = ("settle", "compact", "spheres", "field")
    code = ("import json, sys; from granular.io import provenance; "
            "from granular.pipeline.params import STAGE_CODE; "
            f"print(json.dumps({{k: provenance.fingerprint(*STAGE_CODE[k], root=sys.argv[1]) "
            f"for k in {keys!r}}}))")
    procs = [subprocess.Popen([sys.executable, "-c", code, str(package)],
                              stdout=subprocess.PIPE, text=True) for _ in range(4)]
    outs = [json.loads(p.communicate(timeout=120)[0]) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    expected = fingerprints(package, keys)
    assert all(o == expected for o in outs)
    (store,) = (package / "__pycache__").glob("fingerprints-*.json")
    assert set(json.loads(store.read_text()).values()) <= set(expected.values())


def test_commit_of_a_checkout_and_of_no_checkout(package, tmp_path):
    """The commit, +dirty once a tracked file changes; None outside a git checkout."""
    provenance.commit.cache_clear()
    assert provenance.commit(package) is None
    git = ["git", "-c", "user.email=t@example.com", "-c", "user.name=t"]
    subprocess.run(git + ["init", "-q"], cwd=tmp_path, check=True)
    subprocess.run(git + ["add", "granular"], cwd=tmp_path, check=True)
    subprocess.run(git + ["commit", "-qm", "x"], cwd=tmp_path, check=True)
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=tmp_path, capture_output=True,
                          text=True).stdout.strip()
    provenance.commit.cache_clear()
    assert provenance.commit(package) == head[:12]
    edit(package / "cli.py", "import argparse", "import argparse  # edited")
    provenance.commit.cache_clear()
    assert provenance.commit(package) == head[:12] + "+dirty"
    provenance.commit.cache_clear()


def test_a_dataset_records_its_code_and_its_id_follows_it(tmp_path):
    import xarray as xr
    code = stage_code("spheres")
    ds = xr.Dataset({"x": ("n", [1.0, 2.0])})
    did = datasets.write(ds, tmp_path / "a.nc", "spheres", {"spacing": 0.1}, code=code)
    back = datasets.open_dataset(tmp_path / "a.nc")
    assert back.attrs["granular_code"] == code.fingerprint
    assert back.attrs["granular_code_of"] == "spheres"
    if code.commit:
        assert back.attrs["granular_commit"] == code.commit
    other = code._replace(fingerprint="0" * 16)
    assert datasets.dataset_id("spheres", {"spacing": 0.1}, (), other) != did
    assert datasets.dataset_id("spheres", {"spacing": 0.1}, (), code) == did


def test_an_unknown_entry_is_refused():
    with pytest.raises(KeyError, match="no definition"):
        provenance.fingerprint("granular.pipeline.simulation:no_such_stage")
