"""The engine's guard: non-finite values, excessive overlaps and energy jumps with no source
stop a run with a clear message; the stage keeps the last good state and writes no output."""

import math

import numpy as np
import pytest

from granular.engine import runs
from granular.engine.contact import elastic_energy
from granular.engine.engine import Engine
from granular.engine.status import InstabilityError, SimulationError, Status
from granular.engine.walls import WallSet
from granular.io import datasets
from granular.model import generate
from granular.model.materials import law_coefficients
from granular.model.scene import Scene
from granular.model.timestep import stability_limit, time_scales
from granular.pipeline import simulation

import scenes

R = 0.03
H0 = 0.002          # m, overlap with each wall of the squeezed sphere
DELTA = 0.0002      # m, its initial displacement


def squeezed(scheme="gear5", zeta=0.1, dt=None):
    """A sphere pressed between the z_min and z_max walls (overlap H0 with each), gamma_n
    = 2 zeta w1 with w1 the frequency of one contact, which sets the scene's bound. With two
    contacts the true frequency is w2 = sqrt(2) w1 and the damping ratio gamma_n/w2, so the
    true limit lies below the bound; ``dt`` is given as a fraction of the true limit.
    Returns ``(scene, single-contact bound, true limit)`` (s)."""
    material = Scene.from_mapping({}).material
    m = material.density * 4.0 / 3.0 * math.pi * R ** 3
    w1 = math.sqrt(law_coefficients(material)[0] * R / m)
    gamma = 2.0 * zeta * w1
    mapping = {
        "particles": {"explicit": {"position": [[0.3, 0.3, R - H0 + DELTA]], "radius": R,
                                   "overlap_tolerance": 0.2}},
        "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.7, 0.6, 2 * R - 2 * H0],
                "walls": ["z_min", "z_max"]},
        "gravity": [0.0, 0.0, 0.0],
        "contact": {"alpha": 1, "friction": 0.0, "damping_normal": gamma},
        "integrator": {"scheme": scheme},
        "checkpoint": {"interval": None},
    }
    sc = Scene.from_mapping(mapping)
    p = generate.particles(sc)
    bound = time_scales(sc, p["position"], p["velocity"], p["radius"], p["mass"]).bound
    assert bound == pytest.approx(stability_limit(scheme, round(zeta, 6)) / w1, rel=1e-6)
    w2 = math.sqrt(2.0) * w1
    limit = stability_limit(scheme, round(gamma / w2, 6)) / w2
    if dt is not None:
        assert dt * limit < bound                      # accepted by the scene check
        sc = sc.updated({"integrator": {"dt": dt * limit}})
    return sc, bound, limit


def test_energy_jump_stops_an_unstable_run_with_a_clear_message():
    """Slow growth (no overlap near the limit yet) is caught by the energy guard: the
    message names the time, the particle, the rise against the energy scale, the key and a
    smaller dt; the error carries the last good sample with its contacts, all finite."""
    sc, _, _ = squeezed(dt=1.6)
    eng = Engine(sc, generate.particles(sc))
    with pytest.raises(InstabilityError) as info:
        eng.run(2.0, 1e-3)
    msg = str(info.value)
    assert "energy jump with no source" in msg and "guard.max_energy_jump = 0.1" in msg
    assert "unstable run stopped at t = " in msg and "particle 0" in msg
    assert "try dt <= " in msg and "dt: auto gives" in msg and "stability bound" in msg
    assert eng.failure.status == Status.ENERGY
    assert eng.max_overlap_seen < 0.5 * sc.guard.max_overlap_fraction   # not the overlap guard
    good = info.value.last_good
    assert "contact_first" in good and len(good["contact_first"]) == 2      # both walls
    assert good["time"] < eng.failure.time
    for key in ("position", "velocity", "contact_force", "wall_force"):
        assert np.isfinite(good[key]).all()
    assert float(good["position"][0, 2]) == pytest.approx(R - H0, abs=2e-3)


def test_engine_rewinds_to_the_last_good_sample():
    """After the guard stops it, the engine stands at the last good sample (its time, its
    positions), not at the blown-up state."""
    sc, _, _ = squeezed(dt=1.6)
    eng = Engine(sc, generate.particles(sc))
    with pytest.raises(InstabilityError) as info:
        eng.run(2.0, 1e-3)
    good = info.value.last_good
    assert eng.time == good["time"]
    np.testing.assert_array_equal(eng.particles.pos, good["position"])


def test_stage_keeps_last_good_state_and_writes_no_output(tmp_path):
    """Through the stage runner: no file at the target path (so no NaN written), the last
    good state in <out>.lastgood.nc, readable, finite, named in the message."""
    sc, _, _ = squeezed(dt=1.6)
    out = tmp_path / "traj.nc"
    with pytest.raises(SimulationError) as info:
        simulation.run_trajectory(sc, out, duration=2.0, interval=1e-3)
    lastgood = tmp_path / "traj.lastgood.nc"
    assert not out.exists()
    assert str(lastgood) in str(info.value) and "energy jump" in str(info.value)
    assert info.value.failure.status == Status.ENERGY       # what happened, as a value
    ds = datasets.open_dataset(lastgood, "trajectory-failed")
    for name in ("position", "velocity", "angular_velocity", "contact_force", "contact_point",
                 "state_wall_force"):
        assert np.isfinite(ds[name].values).all(), name
    assert ds["contact_first"].size == 2


def test_far_past_the_bound_is_stopped_before_non_finite_values_reach_a_file(tmp_path):
    """Undamped Verlet at 0.9 of the scene's bound (1.3 x the true limit), sampled only every
    0.1 s: the run is stopped, the kept state is finite and no output is written."""
    sc, bound, limit = squeezed("verlet", zeta=0.0)
    out = tmp_path / "traj.nc"
    sc = sc.updated({"integrator": {"dt": 0.9 * bound}})
    with pytest.raises(SimulationError):
        simulation.run_trajectory(sc, out, duration=1.0, interval=0.1)
    assert not out.exists()
    ds = datasets.open_dataset(tmp_path / "traj.lastgood.nc")
    assert np.isfinite(ds["position"].values).all()


def test_only_the_energy_guard_sees_a_saturating_instability():
    """Past the true limit the sphere's oscillation grows until it leaves a wall in each
    swing and then saturates: no overlap or non-finite value ever trips, the run would end
    with a damped sphere still rattling (kinetic energy that no source supplied). The energy
    guard stops it; switched off (max_energy_jump = inf), the run goes to the end."""
    sc, _, _ = squeezed(dt=1.6)
    eng = Engine(sc, generate.particles(sc), max_energy_jump=math.inf)
    eng.run(5.0, 1e-2)
    assert eng.ke > 1e-2 and eng.max_overlap_seen < 1.0     # rattling, undetected
    guarded = Engine(sc, generate.particles(sc))
    with pytest.raises(InstabilityError):
        guarded.run(5.0, 1e-2)
    assert guarded.failure.status == Status.ENERGY


def test_stable_below_the_true_limit_and_no_false_alarm():
    """At 0.8 of the true limit the oscillation decays and the balance never rises."""
    sc, _, _ = squeezed(dt=0.8)
    eng = Engine(sc, generate.particles(sc))
    eng.run(1.0, 1e-3)
    assert eng.max_energy_growth < 1e-9
    assert eng.ke < 1e-20


@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_no_false_alarm_while_settling_and_compacting(friction):
    """A small packing settles and is compacted (the top wall does work) without the guard
    firing; its energy balance (work of the wall subtracted) never rises measurably."""
    sc = Scene.from_mapping({**scenes.tiny(friction=friction), "checkpoint": {"interval": None}})
    settled = runs.settle(sc)
    eng = Engine(sc, settled.state, WallSet.of_state(settled.state))
    eng.place_wall("z_max", -0.2)
    eng.run(0.05, 1e-3)
    e = eng.energies()
    assert e["wall_work"] > 0.0                        # the wall pushed the particles
    assert eng.max_energy_growth < 1e-3


def test_energies_of_a_sphere_resting_on_the_floor():
    """Elastic energy k h^2/2 (Hooke) or (2/5) kn_coef sqrt(R) h^(5/2) (Hertz), potential
    m g z, kinetic 0; balance their sum."""
    h = 0.001
    for alpha in (1, 1.5):
        sc = Scene.from_mapping({
            "particles": {"explicit": {"position": [[0.3, 0.3, R - h]], "radius": R,
                                       "overlap_tolerance": 0.1}},
            "box": {"walls": ["z_min"]}, "contact": {"alpha": alpha},
            "checkpoint": {"interval": None}})
        eng = Engine(sc, generate.particles(sc))
        kn = law_coefficients(sc.material)[0]
        elastic = 0.5 * kn * R * h * h if alpha == 1 else 0.4 * kn * math.sqrt(R * h) * h * h
        m = eng.particles.mass[0]
        e = eng.energies()
        assert e["elastic"] == pytest.approx(elastic, rel=1e-12)
        assert e["potential"] == pytest.approx(m * 9.81 * (R - h), rel=1e-12)
        assert e["kinetic"] == 0.0 and e["wall_work"] == 0.0
        assert e["balance"] == pytest.approx(elastic + m * 9.81 * (R - h), rel=1e-12)


def test_elastic_energy_includes_the_tangential_springs():
    """kt |xi|^2/2 per frictional contact, kt = kt_coef sqrt(R_ij h)."""
    sc = Scene.from_mapping({
        "particles": {"explicit": {"position": [[0.3, 0.3, 0.1], [0.3, 0.3, 0.1 + 2 * R - 0.001]],
                                   "radius": R, "overlap_tolerance": 0.1}},
        "box": {"walls": []}, "contact": {"friction": 0.3}, "gravity": [0, 0, 0]})
    eng = Engine(sc, generate.particles(sc))
    kn, kt = law_coefficients(sc.material)
    assert (eng.law.kn, eng.law.kt, eng.law.hertz) == (kn, kt, False)
    base = elastic_energy(eng.particles, eng.neighbours, eng.walls, eng.law)
    assert base == pytest.approx(0.5 * kn * 0.5 * R * 0.001 ** 2, rel=1e-12)
    eng.neighbours.xi[0] = [1e-4, 0.0, 0.0]
    with_xi = elastic_energy(eng.particles, eng.neighbours, eng.walls, eng.law)
    assert with_xi - base == pytest.approx(0.5 * kt * math.sqrt(0.5 * R * 0.001) * 1e-8, rel=1e-12)


def test_wall_work_balances_an_undamped_push():
    """An undamped sphere hit by a wall moving at constant speed: the wall's work equals the
    rise of kinetic + elastic energy (the balance stays put)."""
    sc = Scene.from_mapping({
        "particles": {"explicit": {"position": [[0.3, 0.3, 0.2]], "radius": R}},
        "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.7, 0.6, 0.2 + R + 0.001],
                "walls": ["z_max"]},
        "gravity": [0.0, 0.0, 0.0], "contact": {"damping_normal": 0.0},
        "checkpoint": {"interval": None}})
    walls = WallSet(["z_max"], [0.2 + R + 0.001], [[0.0, 0.0, -0.5]])
    eng = Engine(sc, generate.particles(sc), walls)
    e0 = eng.energies()
    eng.run(0.03, 1e-3)
    e = eng.energies()
    assert e["wall_work"] > 0.01 * e["kinetic"] > 0.0
    assert e["kinetic"] + e["elastic"] - e0["kinetic"] == pytest.approx(e["wall_work"], rel=1e-3)


@pytest.mark.parametrize("scheme", ["gear5", "verlet"])
def test_an_overlap_stop_leaves_the_corrected_state_of_its_step(scheme, monkeypatch):
    """A step's corrector pass also runs the next step's predictor
    (granular.engine.integrate._finish_rows), but not after a step the overlap guard stops: the
    engine fails in the corrected state of the offending step, that of a run of as many steps
    with the guard off (to rounding: a code that took a prediction back would pass too)."""
    scene, p = scenes.packing(0.3, scheme)
    p = dict(p, velocity=p["velocity"] + [0.0, 0.0, -1.0])     # pressed into the floor
    start = Engine(scene, p)._largest_overlap()
    tight = scene.updated({"guard": {"max_overlap_fraction": 1.2 * start,
                                     "max_energy_jump": None}})
    seen = {}

    def record(self, status, worst, particle, energy=None):
        seen.update(step=self.step, status=status, worst=worst,
                    **{k: getattr(self.particles, k).copy() for k in ("pos", "vel", "omega",
                                                                      "acc", "d3", "alpha")})
        raise RuntimeError("stopped")

    monkeypatch.setattr(Engine, "_fail", record)
    eng = Engine(tight, p)
    with pytest.raises(RuntimeError, match="stopped"):
        eng.run(400 * eng.dt, 400 * eng.dt)
    assert seen["status"] == Status.OVERLAP and 1 < seen["step"] < 400
    ref = Engine(scene.updated({"guard": {"max_overlap_fraction": 0.5}}), p)
    ref.run(seen["step"] * ref.dt, 400 * ref.dt)
    assert seen["worst"] > 1.2 * start
    for name in ("pos", "vel", "omega", "acc", "alpha") + (("d3",) if scheme == "gear5" else ()):
        want = getattr(ref.particles, name)
        assert np.abs(seen[name] - want).max() <= 1e-12 * np.abs(want).max(), name
