"""The error-against-run-time study and the stability suite: the analytic cases converge at
their observed orders, the summary's fits and recommendation, the figure and table drawn
from the dataset only, the compaction study on a tiny packing, the stability suite's
records, and the studies' rules."""

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from granular.engine import runs
from granular.engine.status import InstabilityError
from granular.io import datasets
from granular.model.scene import Scene
from granular.model.timestep import COORDINATION, DEFAULT_DT_FRACTION
from granular.plots import studies as plot_studies
from granular.plots import style
from granular.studies.error_vs_runtime import cases, compaction, measure, report, stages, summary
from granular.studies.stability import cases as scases
from granular.studies.stability import report as sreport
from granular.studies.stability import stages as sstages
from granular.studies.stability import trial as strial

import scenes

ROOT = Path(__file__).resolve().parents[2]
FEW = (0.005, 0.01, 0.02)


def errors_of(name, scheme, fractions=FEW):
    """Worst-phase relative errors of each quantity of a case at each fraction."""
    period = cases.case(name, scheme).period
    out = {q: [] for q in cases.QUANTITIES[name]}
    for f in fractions:
        dt = f * period
        trials = [cases.case(name, scheme, dt, ph) for ph in cases.PHASES[name]]
        measured = [r.measure(r.engine(dt)) for r in trials]
        for q in out:
            out[q].append(max(abs(m[q] / trials[0].exact[q] - 1.0) for m in measured))
    return {q: np.array(v) for q, v in out.items()}


@pytest.fixture(scope="module")
def impact_errors():
    return {(n, s): errors_of(n, s) for n in ("hooke", "hertz") for s in cases.SCHEMES}


# ------------------------------------------------------------------ analytic convergence


@pytest.mark.parametrize("scheme", cases.SCHEMES)
@pytest.mark.parametrize("name", ["hooke", "hertz"])
def test_impacts_converge_at_their_observed_order(impact_errors, name, scheme):
    """On dt_fraction 0.005, 0.01, 0.02 every quantity's error falls at each halving, with
    the slope of log error against log dt within 0.35 of the order the study observes."""
    for q, err in impact_errors[name, scheme].items():
        assert np.all(np.diff(err) > 0), (q, err)
        p, _, n = summary.fit_order(np.array(FEW), err)
        assert n == len(FEW)
        assert abs(p - summary.OBSERVED_ORDERS[name, q, scheme]) < 0.35, (q, p)


@pytest.mark.parametrize("scheme", cases.SCHEMES)
def test_the_default_fraction_meets_the_target_accuracy(scheme):
    """At each scheme's default dt_fraction (the study's recommendation) the impacts'
    restitution, contact time, peak overlap and rebound speed are within the study's target
    (0.5 %) of their closed forms."""
    f = DEFAULT_DT_FRACTION[scheme]
    for name in ("hooke", "hertz"):
        for q, err in errors_of(name, scheme, (f,)).items():
            assert err[0] <= summary.TARGET, (name, q, err[0])


def test_gear5_at_least_as_accurate_as_verlet_at_equal_dt(impact_errors):
    """At each dt Gear-5's errors on the Hooke impact are below Verlet's (by orders of
    magnitude), and on the Hertz impact's contact time and peak overlap too."""
    for name, quantities in (("hooke", ("restitution", "contact_time")),
                             ("hertz", ("contact_time", "peak_overlap"))):
        for q in quantities:
            g, v = impact_errors[name, "gear5"][q], impact_errors[name, "verlet"][q]
            assert np.all(g <= v), (name, q, g, v)
    assert np.all(impact_errors["hooke", "gear5"]["restitution"]
                  < 0.01 * impact_errors["hooke", "verlet"]["restitution"])


@pytest.mark.parametrize("scheme", cases.SCHEMES)
def test_sliding_to_rolling_is_exact(scheme):
    """Constant forces while sliding and the conserved angular momentum about the contact
    point make t* and v_f exact to round-off at any stable dt, against the closed forms with
    the lever R - h_s (5 v0/7 and 2 v0/(7 mu g) to 1e-4)."""
    c = cases.case("sliding", scheme)
    assert c.exact["final_speed"] == pytest.approx(5.0 / 7.0, rel=1e-3)
    assert c.exact["transition_time"] == pytest.approx(2.0 / (7.0 * 0.3 * 9.81), rel=1e-3)
    for f in (0.01, 0.04):
        m = c.measure(c.engine(f * c.period))
        for q in cases.QUANTITIES["sliding"]:
            assert abs(m[q] / c.exact[q] - 1.0) < summary.ROUNDOFF, q


def test_hooke_closed_form_and_measurement_agree_with_the_engine_at_fine_dt():
    """At dt_fraction 0.0025 Gear-5's restitution and contact time match the closed forms to
    1e-6, and the measurement is phase-independent to that level."""
    errs = errors_of("hooke", "gear5", (0.0025,))
    assert errs["restitution"][0] < 1e-6 and errs["contact_time"][0] < 1e-8


# ------------------------------------------------------------------ measurement helpers


def test_hermite_peak_is_fourth_order():
    """Peak of sin(t) sampled with its derivative: the error falls ~16 x per halving."""
    errs = []
    for h in (0.2, 0.1, 0.05):
        t = np.arange(0.3, 3.0, h)
        _, peak = measure.hermite_peak(t, np.sin(t), np.cos(t))
        errs.append(abs(peak - 1.0))
    assert errs[0] / errs[1] > 10 and errs[1] / errs[2] > 10


def test_crossing_helpers():
    """Free flight crosses h = 0 at t - h/h'; linear interpolation of a sampled contact; the
    parabola vertex of a sampled parabola is exact."""
    assert measure.free_flight_zero(2.0, -0.3, 0.1) == pytest.approx(5.0)
    t = np.linspace(0.0, 1.0, 11)
    h = 0.25 - (t - 0.5) ** 2 - 0.1
    t_on, t_off = measure.contact_times(t, h)
    assert t_on == pytest.approx(0.5 - math.sqrt(0.15), abs=5e-3)
    assert t_off == pytest.approx(0.5 + math.sqrt(0.15), abs=5e-3)
    assert measure.parabola_peak(h) == pytest.approx(0.15, rel=1e-12)


# ----------------------------------------------------------------- summary and outputs


def synthetic_rows():
    """Rows with known errors: e = 3 f^2 (Gear-5) and 0.5 f (Verlet) for one impact case,
    round-off for another, and an unstable compaction run."""
    rows = []
    for scheme, law in (("gear5", lambda f: 3.0 * f ** 2), ("verlet", lambda f: 0.5 * f)):
        for f in cases.FRACTIONS[:6]:
            for q in ("restitution", "contact_time"):
                rows.append(dict(case="hooke", quantity=q, scheme=scheme, dt_fraction=f,
                                 dt=f * 1e-2, value=1.0 + law(f), exact=1.0, error=law(f),
                                 run_time=1e-4 / f, bound_fraction=0.2, stable=1))
            rows.append(dict(case="sliding", quantity="final_speed", scheme=scheme,
                             dt_fraction=f, dt=f * 1e-3, value=1.0, exact=1.0, error=1e-14,
                             run_time=1e-3 / f, bound_fraction=0.2, stable=1))
        for f, stable in ((0.01, 1), (0.02, 1), (0.04, 0)):
            for q in cases.QUANTITIES["compaction"]:
                rows.append(dict(case="compaction_mu0.3", quantity=q, scheme=scheme,
                                 dt_fraction=f, dt=f * 1e-2, value=np.nan, exact=np.nan,
                                 error=1e-4 * f if stable else np.nan, run_time=0.01 / f,
                                 bound_fraction=0.1, stable=stable))
    return rows


def test_summary_fits_orders_and_recommends():
    """The fitted orders of known power laws, the largest fraction within the target, the
    round-off case marked exact, and the recommendation: the smallest over the critical
    quantities (Verlet: 0.5 f <= 0.005 up to f = 0.01; Gear-5: limited by the unstable
    compaction run at 0.04, so 0.02)."""
    s = summary.summarise([summary.rows_dataset(synthetic_rows())])
    fits = {(c, q, sc): k for k, (c, q, sc) in enumerate(zip(
        *(s[v].values.astype(str) for v in ("fit_case", "fit_quantity", "fit_scheme"))))}
    k = fits["hooke", "restitution", "gear5"]
    assert s["order"].values[k] == pytest.approx(2.0, abs=1e-9)
    assert s["error_at_default"].values[k] == pytest.approx(
        3.0 * DEFAULT_DT_FRACTION["gear5"] ** 2, rel=1e-9)           # at the scheme's default
    assert s["error_at_default"].values[fits["hooke", "restitution", "verlet"]] == pytest.approx(
        0.5 * DEFAULT_DT_FRACTION["verlet"], rel=1e-9)
    other = summary.summarise([summary.rows_dataset(synthetic_rows())],
                              defaults={"gear5": 0.01, "verlet": 0.02})
    assert other["error_at_default"].values[k] == pytest.approx(3e-4, rel=1e-9)
    assert s["fraction_from_fit"].values[k] == pytest.approx(math.sqrt(0.005 / 3.0), rel=1e-9)
    assert s["fraction_within_target"].values[fits["hooke", "restitution", "verlet"]] == 0.01
    assert s["order"].values[fits["hooke", "restitution", "verlet"]] == pytest.approx(1.0)
    assert s["exact_to_roundoff"].values[fits["sliding", "final_speed", "gear5"]] == 1
    rec = dict(zip(s["scheme_name"].values.astype(str), s["recommended_dt_fraction"].values))
    assert rec == {"gear5": 0.02, "verlet": 0.01}
    assert "compaction_mu0.3" in str(s["recommendation_set_by"].values[0])


def test_figure_and_table_come_from_the_dataset(tmp_path):
    """The summary written and read back: the PNG has the figure's pixel size; the table
    has one row per fit with the dataset's order and error, and the recommendation."""
    s = summary.summarise([summary.rows_dataset(synthetic_rows())])
    datasets.write(s, tmp_path / "evr.nc", "study-error-vs-runtime", {})
    s = datasets.open_dataset(tmp_path / "evr.nc")
    plot_studies.error_vs_runtime(s, tmp_path / "evr.png")
    with Image.open(tmp_path / "evr.png") as im:
        assert im.size == tuple(round(x * style.DPI) for x in plot_studies.FIGSIZE)
    md = report.markdown(s)
    rows = [line for line in md.splitlines() if line.startswith("| ") and "---" not in line]
    assert len(rows) == 1 + s.sizes["fit"]
    k = [i for i, c in enumerate(s["fit_case"].values) if c == "hooke"][0]
    assert f"| {s['order'].values[k]:.2f} | {s['error_at_default'].values[k]:.2e} |" in md
    assert "dt_fraction = 0.02 keeps" in md and "dt_fraction = 0.01 keeps" in md
    assert "| exact |" in md
    assert "compaction_mu0.3, Gear-5, dt_fraction = 0.04" in md


def test_run_analytic_and_summary_write_datasets(tmp_path):
    """The analytic stage at two fractions (plus each scheme's limit), then the summary:
    provenance attributes, one row per case, quantity, scheme and fraction, figure and table."""
    stages.run_analytic(tmp_path / "analytic.nc", repeat=1, fractions=(0.01, 0.02))
    ds = datasets.open_dataset(tmp_path / "analytic.nc", "study-analytic")
    for attr in ("dataset_id", "parameters", "granular_version", "created", "history"):
        assert attr in ds.attrs
    assert set(ds["case"].values) == {"hooke", "hertz", "sliding"}
    n_q = sum(len(cases.QUANTITIES[c]) for c in ("hooke", "hertz", "sliding"))
    assert ds.sizes["run"] == n_q * len(cases.SCHEMES) * 3
    assert np.isfinite(ds["error"].values).all() and (ds["run_time"].values > 0).all()
    w = stages.run_summary([tmp_path / "analytic.nc"], tmp_path / "s.nc", tmp_path / "s.png",
                      tmp_path / "s.md")
    assert w.attrs["parents"] == ds.attrs["dataset_id"]
    assert ((tmp_path / "s.png").stat().st_size > 10000
            and "hooke" in (tmp_path / "s.md").read_text())


@pytest.fixture(scope="module")
def tiny_settled():
    sc = Scene.from_mapping({**scenes.tiny(friction=0.3), "checkpoint": {"interval": None}})
    return sc, runs.settle(sc).state


def test_compaction_study_on_a_tiny_packing(tiny_settled):
    """Each scheme's compaction errors against its own run at half the finest step are small
    and fall with dt; time steps divide the sample interval; the two references agree."""
    sc, state = tiny_settled
    rows, between = compaction.compaction_rows(sc, state, "compaction_mu0.3",
                                      fractions=(0.005, 0.01, 0.02), duration=0.05,
                                      reference_fraction=0.0025)
    assert len(rows) == 2 * 3 * 3
    for r in rows:
        assert r["stable"] == 1 and np.isfinite(r["error"]) and r["error"] < 1e-3
        n = sc.compact.sample_interval / r["dt"]
        assert n == pytest.approx(round(n), abs=1e-6)
    for scheme in cases.SCHEMES:
        e = [r["error"] for r in rows if r["scheme"] == scheme and r["quantity"] == "sigma33"]
        assert e[0] < e[-1]
    assert all(v < 1e-3 for v in between.values())
    ds = summary.compaction_dataset(rows, {"compaction_mu0.3": between})
    assert ds["reference_difference"].shape == (1, 3)


# ---------------------------------------------------------------------- stability suite


def test_glass_settles_with_auto_dt_without_the_guard_firing():
    """Glass (E = 70 GPa, nu = 0.22, rho = 2500): dt: auto (about 1e-6 s) settles a packing
    for 0.05 s with tiny overlaps and no energy growth."""
    c = {c.name: c for c in scases.cases(duration=0.05)}["stiffness_glass"]
    assert c.scene.material.youngs_modulus == 7.0e10
    assert c.scene.material.poisson_ratio == 0.22 and c.scene.material.density == 2500.0
    rec = strial.run_auto(c)
    assert rec["auto_stable"] == 1 and rec["auto_message"] == ""
    assert rec["dt_auto"] < 1.5e-6
    assert rec["max_overlap"] < 0.01
    assert rec["energy_growth"] < 1e-9 and rec["guard_growth"] < 1e-9


@pytest.mark.parametrize("zeta", [5, 20])
def test_overdamped_packings_settle_with_auto_dt(zeta):
    """gamma_n at 5 and 20 x critical: the damping rates of a particle's contacts add, so dt
    auto keeps the summed rate (COORDINATION contacts) inside Gear-5's stability range and the
    packing settles for 0.5 s with no energy growth (half the single-contact bound, the old
    choice, went unstable for zeta = 5; for zeta = 20 it is even above the true single-contact
    bound, which no longer saturates at zeta = 5)."""
    c = {c.name: c for c in scases.cases(duration=0.5)}[f"overdamped_zeta{zeta}"]
    rec = strial.run_auto(c)
    assert rec["auto_stable"] == 1, rec["auto_message"]
    assert rec["energy_growth"] < 1e-9 and rec["guard_growth"] < 1e-9
    gamma = c.scene.contact.damping_normal
    assert rec["dt_auto"] * COORDINATION * gamma <= 0.164        # Gear-5's real-axis range
    single = c.engine().time_scales.bound
    assert single * gamma == pytest.approx(0.1633, rel=0.01)     # one contact: gamma dt < 0.163


@pytest.mark.parametrize("name", ["single_sphere", "impact_pair_5mps"])
def test_too_large_dt_is_refused_and_the_forced_run_stopped_cleanly(name, tmp_path):
    """3 x the bound: the scene is refused with a message naming the bound; forced past the
    check, the guard stops it with time, particle and suggested dt, no output is written and
    the kept last good state is finite."""
    c = {c.name: c for c in scases.cases(duration=0.2)}[name]
    rec = strial.run_too_large(c, str(tmp_path))
    assert rec["refused"] == 1 and rec["names_bound"] == 1
    assert "stability bound" in rec["refusal_message"]
    assert rec["forced_stopped"] == 1 and rec["forced_factor"] == 3.0
    assert "unstable run stopped at t = " in rec["forced_message"]
    assert "particle" in rec["forced_message"] and "try dt <= " in rec["forced_message"]
    assert rec["output_written"] == 0
    assert rec["lastgood_written"] == 1 and rec["lastgood_finite"] == 1


def test_overlap_message_with_the_energy_guard_off():
    """With ``guard.max_energy_jump: null`` the overlap stop still judges the energy balance,
    by the guard's default allowance: the 20 m/s impact (energy held) is blamed on the
    material, not on the time step."""
    case = {c.name: c for c in scases.cases(duration=0.05)}["impact_wall_20mps"]
    eng = case.engine(scene=case.scene.updated({"guard": {"max_energy_jump": None}}))
    assert not np.isfinite(eng.max_energy_jump)
    with pytest.raises(InstabilityError, match="a smaller dt will not help"):
        eng.run(case.duration, 0.001)


def test_suite_records_and_table(tmp_path):
    """Impacts: the largest overlap is the closed form's; 20 m/s exceeds the guard's overlap
    on the paper's soft material and is stopped there, with a message that names the material,
    not the time step, as the cause. The table lists every case."""
    chosen = {c.name: c for c in scases.cases(duration=0.05)}
    records = [strial.run_case(chosen[n], str(tmp_path))
               for n in ("impact_wall_1mps", "impact_wall_20mps", "undamped")]
    one, fast, undamped = records
    assert one["auto_stable"] == 1
    assert one["max_overlap"] == pytest.approx(one["expected_overlap"], rel=0.01)
    assert fast["expected_overlap"] > 1.5 and fast["auto_stable"] == 0
    assert "overlap" in fast["auto_outcome"]
    # at dt: auto with the energy balance held, the message does not blame the time step
    assert "a smaller dt will not help" in fast["auto_message"]
    assert "try dt <=" not in fast["auto_message"]
    # past the bound it does (the forced run of the same impact)
    assert "try dt <=" in fast["forced_message"]
    assert abs(undamped["energy_change"]) < 1e-3 and undamped["energy_growth"] < 1e-3
    ds = sreport.suite_dataset(records)
    datasets.write(ds, tmp_path / "cases.nc", "study-stability", {})
    sstages.run_table([tmp_path / "cases.nc"], tmp_path / "stability.nc", tmp_path / "stability.md")
    md = (tmp_path / "stability.md").read_text()
    for r in records:
        assert f"| {r['case']} |" in md
    assert "stopped by the guard (overlap)" in md
    back = datasets.open_dataset(tmp_path / "stability.nc", "study-stability-table")
    assert list(back["case"].values) == [r["case"] for r in records]


def test_deep_column_scene_and_a_short_run(tmp_path):
    """The column's geometry (count, tight grid over the paper's footprint) and a small
    column's record from the rule's stage function."""
    c = scases.deep_column_case(20000, 1.0)
    assert c.scene.particles.count == 20000 and c.scene.contact.friction == 0.0
    assert c.meta["height"] == pytest.approx(278 * 0.0705)
    sstages.run_column(tmp_path / "col.nc", count=144, duration=0.05)
    ds = datasets.open_dataset(tmp_path / "col.nc", "study-stability")
    assert ds["n_particles"].values[0] == 144 and ds["auto_stable"].values[0] == 1


# ---------------------------------------------------------------------------- workflow


def test_study_rules_resolve_in_a_dry_run(tmp_path):
    """A Snakefile that includes the studies' rules after common.smk, with the simulation,
    the analysis and the table they read: `snakemake -n` plans each study rule for the
    outputs of the plan's study jobs (default config: the paper's two scenes)."""
    for d in ("workflow", "config", "profiles"):
        shutil.copytree(ROOT / d, tmp_path / d, ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "Snakefile").write_text(
        'configfile: "config/config.yaml"\n'
        'include: "workflow/rules/common.smk"\n'
        'include: "workflow/rules/simulate.smk"\n'
        'include: "workflow/rules/analyse.smk"\n'
        'include: "workflow/rules/studies.smk"\n'
        'include: "workflow/rules/outputs.smk"\n'
        "rule all:\n    input: [p for stage, wc in PLAN.jobs() if stage.startswith('study-')"
        " for p in PLAN.outputs_of(stage, **wc)]\n")
    proc = subprocess.run([sys.executable, "-m", "snakemake", "-n", "-c", "2"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = proc.stdout
    for rule in ("study_analytic", "study_compaction", "study_error_vs_runtime",
                 "study_stability_cases", "study_deep_column", "study_stability",
                 "study_sensitivity", "study_structure", "structure", "study_box_fit",
                 "stress_table"):
        assert rule in out, rule
    assert "results/paper_mu0.3/settled.nc" in out


def test_the_discretisation_error_is_set_beside_the_ensembles_spread(tmp_path):
    """σ33 over a scene's three seeds of -1500, -1600, -1700 Pa: a spread of 100/1600; the
    report sets the compaction case's error at each scheme's default step beside it."""
    import yaml

    from granular.analysis.quantities import QUANTITIES
    from granular.model.timestep import DEFAULT_DT_FRACTION
    values = yaml.safe_load((Path(__file__).resolve().parents[2] / "workflow" / "data"
                             / "paper_values.yaml").read_text())
    ref = datasets.paper_reference_dataset(values)
    members = {seed: {q.name: 0.0 for q in QUANTITIES} | {"eq1_zz": s33}
               for seed, s33 in ((1, -1500.0), (2, -1600.0), (3, -1700.0))}
    ens = datasets.ensemble_dataset({"paper_mu0.3": ("mu0.3", members)}, ref)
    s = summary.summarise([summary.rows_dataset(synthetic_rows())])
    s = summary.with_spread(s, ens, {"compaction_mu0.3": "paper_mu0.3"})
    assert float(s["spread_sigma33_mean"][0]) == -1600.0
    assert float(s["spread_sigma33_std"][0]) == pytest.approx(100.0)
    assert float(s["spread_relative"][0]) == pytest.approx(100.0 / 1600.0)
    assert int(s["spread_members"][0]) == 3
    datasets.write(s, tmp_path / "evr.nc", "study-error-vs-runtime", {})
    md = report.markdown(datasets.open_dataset(tmp_path / "evr.nc"))
    assert "## Numerical error against the packing's spread" in md
    k = [i for i, (c, q, sc) in enumerate(zip(*(s[v].values.astype(str) for v in (
        "fit_case", "fit_quantity", "fit_scheme")))) if (c, q, sc) == ("compaction_mu0.3",
                                                                       "sigma33", "gear5")][0]
    err = float(s["error_at_default"].values[k])     # the rows' 1e-4 f, at the stable end
    assert err == pytest.approx(1e-4 * min(DEFAULT_DT_FRACTION["gear5"], 0.02))
    ratio = err / (100.0 / 1600.0)
    assert f"| compaction_mu0.3 | Gear-5 | {err:.2e} | 6.25e-02 (3) | {ratio:.2g}: " in md
    assert f"{1 / ratio:.3g} times below the spread" in md
