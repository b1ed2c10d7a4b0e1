"""Tests for the paper's two stages in granular.engine.runs: settling under gravity (stopping rule,
static equilibrium against the walls, snapshots, determinism, the frictionless kernel) and the
compaction by the moving top wall (placement, motion, strain)."""

import math

import numpy as np
import pytest

from granular.engine import runs
from granular.engine.engine import Engine
from granular.engine.status import SettleError
from granular.io import datasets
from granular.model import generate
from granular.model.scene import WALL_LABELS, Scene
from granular.pipeline import simulation
from granular.pipeline.params import parameters

G = 9.81
# A small paper-like scene: paper material and law, 36 particles in a 0.3 x 0.3 m box (4 layers
# of 3 x 3 cells), which settle into about two layers that press on the lateral walls.
BASE = {
    "name": "small",
    "particles": {"count": 36, "total_mass": None},
    "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.3, 0.3, None]},
    "settle": {"kinetic_energy_threshold": 1e-6, "window": 0.2, "max_time": 10.0,
               "sample_interval": 0.01, "snapshot_times": [0.5]},
    "compact": {"duration": 0.05, "sample_interval": 0.01, "velocity": -0.01},
}
FLOOR, TOP = WALL_LABELS.index("z_min"), WALL_LABELS.index("z_max")


def make_scene(friction=0.0, **sections):
    mapping = {k: dict(v) if isinstance(v, dict) else v for k, v in BASE.items()}
    mapping["contact"] = {"friction": friction}
    for key, value in sections.items():
        mapping[key] = {**mapping.get(key, {}), **value}
    return Scene.from_mapping(mapping)


@pytest.fixture(scope="module")
def scene0():
    return make_scene(0.0)


@pytest.fixture(scope="module")
def settled0(scene0):
    return runs.settle(scene0)


@pytest.fixture(scope="module")
def settled3():
    return runs.settle(make_scene(0.3))


def weight(state):
    return state["mass"].sum() * G


# ------------------------------------------------------------------ stopping rule


def test_settle_stops_when_kinetic_energy_stays_below_threshold(settled0, scene0):
    """The run ends at the first sample whose trailing window of KE is all below the threshold."""
    s = scene0.settle
    t, ke = settled0.time, settled0.kinetic_energy
    assert len(t) == len(ke) > 50
    assert t[0] == 0.0
    spacing = np.diff(t)
    np.testing.assert_allclose(spacing, spacing[0], rtol=1e-9)
    assert abs(spacing[0] - s.sample_interval) <= settled0.dt
    tol = 0.5 * spacing[0]

    def calm(k):
        in_window = (t >= t[k] - s.window - tol) & (t <= t[k])
        return t[k] >= s.window - tol and ke[in_window].max() < s.kinetic_energy_threshold

    assert calm(len(t) - 1)
    assert not any(calm(k) for k in range(len(t) - 1))
    assert t[-1] <= s.max_time
    assert ke.max() > 100 * s.kinetic_energy_threshold       # it really had to settle


def test_kinetic_energy_history_matches_the_state(settled0):
    """The last KE sample is 1/2 m v^2 + 1/2 (2/5 m R^2) w^2 of the settled state."""
    st = settled0.state
    m, r = st["mass"], st["radius"]
    ke = 0.5 * (m * (st["velocity"] ** 2).sum(axis=1)).sum() \
        + 0.5 * (0.4 * m * r ** 2 * (st["angular_velocity"] ** 2).sum(axis=1)).sum()
    assert math.isclose(settled0.kinetic_energy[-1], ke, rel_tol=1e-10)
    assert math.isclose(st["time"], settled0.time[-1], rel_tol=1e-12)


def test_initial_kinetic_energy_is_that_of_the_generated_particles(settled0, scene0):
    """KE at t = 0 is 1/2 sum m v^2 of the generated particles (no spin at the start)."""
    p = generate.particles(scene0)
    ke0 = 0.5 * (p["mass"] * (p["velocity"] ** 2).sum(axis=1)).sum()
    assert math.isclose(settled0.kinetic_energy[0], ke0, rel_tol=1e-12)


# -------------------------------------------------------------------- equilibrium


def test_floor_carries_the_weight_frictionless(settled0):
    """mu = 0: the force on the floor is minus the weight within 0.5 %, purely normal."""
    wf = settled0.state["wall_force"]
    w = weight(settled0.state)
    assert abs(wf[FLOOR, 2] + w) < 0.005 * w, (wf[FLOOR, 2], -w)
    np.testing.assert_array_equal(wf[FLOOR, :2], 0.0)
    np.testing.assert_array_equal(wf[TOP], 0.0)             # no top wall in this stage


def test_opposite_lateral_walls_balance_frictionless(settled0):
    """mu = 0: the x walls' and the y walls' reactions are equal and opposite to ~1 %."""
    wf = settled0.state["wall_force"]
    w = weight(settled0.state)
    for lo, hi, axis in ((0, 1, 0), (2, 3, 1)):
        f_lo, f_hi = wf[lo, axis], wf[hi, axis]
        # pushed outwards
        assert f_lo < -0.01 * w and f_hi > 0.01 * w, (WALL_LABELS[lo], f_lo, f_hi)
        assert abs(f_lo + f_hi) < 0.01 * max(abs(f_lo), abs(f_hi)), (f_lo, f_hi)
        other = [a for a in range(3) if a != axis]
        np.testing.assert_array_equal(wf[[lo, hi]][:, other], 0.0)   # frictionless: normal only


def test_walls_carry_the_weight_with_friction(settled3):
    """mu = 0.3: floor plus the lateral walls' vertical forces sum to minus the weight; x, y
    balance."""
    wf = settled3.state["wall_force"]
    w = weight(settled3.state)
    assert abs(wf[:5, 2].sum() + w) < 0.005 * w, (wf[:5, 2], -w)
    assert np.abs(wf[:4, 2]).sum() > 1e-3 * w              # friction on the side walls is at work
    assert np.abs(wf[:, :2].sum(axis=0)).max() < 0.01 * w  # no net horizontal force
    assert wf[0, 0] < 0 < wf[1, 0] and wf[2, 1] < 0 < wf[3, 1]


def test_particles_rest_inside_the_box(settled0):
    """The settled particles lie inside the box with overlaps far below the guard."""
    st = settled0.state
    pos, r = st["position"], st["radius"]
    assert (pos[:, 2] - r > -0.05 * r).all()
    for a in range(2):
        assert (pos[:, a] - r > -0.05 * r).all() and (0.3 - pos[:, a] - r > -0.05 * r).all()
    assert (np.linalg.norm(st["velocity"], axis=1) < 0.01).all()


# ---------------------------------------------------------------------- snapshots


def test_snapshot_holds_the_positions_at_the_requested_time(settled0, scene0):
    """The t = 0.5 s snapshot is taken within a sample of 0.5 s and holds the positions then."""
    assert set(settled0.snapshots) == {0.5}
    t_snap, pos_snap = settled0.snapshots[0.5]
    dt = settled0.dt
    assert 0.5 - 0.5 * dt <= t_snap <= 0.5 + scene0.settle.sample_interval + dt
    # an independent run of the same scene straight to that instant
    eng = Engine(scene0, generate.particles(scene0), dt=dt)
    steps = int(round(t_snap / dt))
    eng.run(steps * dt, steps * dt)
    assert eng.step == steps
    np.testing.assert_array_equal(pos_snap, eng.particles.pos)
    assert not np.allclose(pos_snap, settled0.state["position"], atol=1e-3)   # still moving then


def test_snapshot_at_time_zero_is_the_initial_grid():
    """A snapshot at t = 0 holds the generated positions."""
    scene = make_scene(0.0, settle={"snapshot_times": [0.0], "max_time": 0.4,
                                    "kinetic_energy_threshold": 10.0, "window": 0.05})
    result = runs.settle(scene)         # "settled" at once: KE is far below 10 J
    t0, p0 = result.snapshots[0.0]
    assert t0 == 0.0
    np.testing.assert_array_equal(p0, generate.particles(scene)["position"])


# -------------------------------------------------------------------- determinism


def test_same_seed_bit_identical(settled0, scene0):
    """Settling the same scene twice gives bit-for-bit the same state and history."""
    again = runs.settle(scene0)
    for key in ("position", "velocity", "angular_velocity", "contact_first", "contact_second",
                "contact_force", "wall_force"):
        assert np.array_equal(again.state[key], settled0.state[key]), key
    assert np.array_equal(again.kinetic_energy, settled0.kinetic_energy)
    assert np.array_equal(again.time, settled0.time)


def test_frictionless_kernel_equals_general_kernel_at_mu0(scene0):
    """mu = 0: the frictionless path and the general (frictional) path give identical
    trajectories."""
    p = generate.particles(scene0)
    plain = Engine(scene0, p)
    forced = Engine(scene0, p)
    assert not forced.frictional
    forced.law = forced.law._replace(frictional=True)
    forced.walls = forced.walls._replace(xi=np.zeros((forced.n, len(forced.wallset.labels), 3)))
    forced.neighbours = forced.neighbours._replace(
        xi=np.zeros((len(forced.neighbours.j), 3)))
    frames = {id(plain): [], id(forced): []}

    def sample(e):
        frames[id(e)].append((e.particles.pos.copy(), e.particles.vel.copy(), e.wall_forces(),
                              e.ke))

    plain.run(0.6, 0.05, sample)
    forced.run(0.6, 0.05, sample)
    assert len(frames[id(plain)]) == len(frames[id(forced)]) == 12
    for a, b in zip(frames[id(plain)], frames[id(forced)]):
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
        assert np.array_equal(a[2], b[2]) and a[3] == b[3]
    assert plain.n_rebuilds == forced.n_rebuilds > 1
    np.testing.assert_array_equal(forced.particles.omega, 0.0)
    assert len(forced.neighbours.xi) == len(forced.neighbours.j)   # history followed the rebuilds
    c1, c2 = plain.contacts(), forced.contacts()
    assert len(c1["contact_first"]) > 10
    for key in ("contact_first", "contact_second", "contact_force", "contact_point"):
        assert np.array_equal(c1[key], c2[key]), key


# ------------------------------------------------------------------------- failure


def test_settle_error_when_max_time_too_short():
    """max_time too short raises SettleError naming settle.max_time and the threshold, with the
    last state."""
    scene = make_scene(0.0, settle={"max_time": 0.05, "snapshot_times": []})
    with pytest.raises(SettleError) as info:
        runs.settle(scene)
    msg = str(info.value)
    assert "settle.max_time" in msg and "0.05" in msg
    assert "kinetic_energy_threshold" in msg and "1e-06" in msg
    last = info.value.last_good
    assert last is not None and last["position"].shape == (36, 3)
    assert abs(last["time"] - 0.05) <= 0.01
    assert "contact_first" in last


def _spinning_top(energy):
    """One sphere dropped 1 mm onto the floor (frictional), spinning at 20 rad/s about the
    vertical: its contact normal, so no contact force has a torque that damps that spin."""
    return Scene.from_mapping({
        "name": "top", "contact": {"friction": 0.3},
        "particles": {"explicit": {"position": [[0.1, 0.1, 0.051]], "radius": 0.05,
                                   "angular_velocity": [[0.0, 0.0, 20.0]]}},
        "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.2, 0.2, None]},
        "settle": {"kinetic_energy_threshold": 1e-6, "window": 0.2, "max_time": 1.0,
                   "snapshot_times": [], "energy": energy}})


def test_a_spin_about_the_contact_normal_is_kept_and_the_translational_rule_ends():
    """The spin's energy (1/5 m R^2 w^2, some 0.04 J) stays to 1e-9 while the bounce dies
    out: judged on the total energy the settling never ends; judged on the translational
    energy it ends as soon as the bounce has died out, with the spin unchanged."""
    with pytest.raises(SettleError) as info:
        runs.settle(_spinning_top("total"))
    assert "settle.energy" in str(info.value)
    done = runs.settle(_spinning_top("translational"))
    st = done.state
    spin = 0.5 * 0.4 * st["mass"][0] * 0.05 ** 2 * 20.0 ** 2
    np.testing.assert_allclose(st["angular_velocity"][0], [0.0, 0.0, 20.0], atol=1e-9)
    np.testing.assert_allclose(done.kinetic_energy[-1], spin + done.translational_energy[-1],
                               rtol=1e-9)
    assert done.translational_energy[-1] < 1e-6 < done.translational_energy.max()
    assert done.time[-1] < 1.0


# ----------------------------------------------------------------------- compaction


def compacted_dt_tol(ds, duration):
    """Relative tolerance of 'the run lasts duration': half a time step over the duration."""
    return 0.5 * float(ds["dt"].values) / duration + 1e-12


@pytest.fixture(scope="module")
def compacted(scene0, settled0):
    return runs.compact(scene0, settled0.state)


def test_top_wall_starts_touching_the_highest_particle(compacted, settled0):
    """The top wall is placed at max(z + R) of the settled packing, with no force at t = 0."""
    st = settled0.state
    z0 = (st["position"][:, 2] + st["radius"]).max()
    assert compacted.time[0] == 0.0
    # at z0, or the few ulps above it that keep the overlap of the kernels' rounding <= 0
    assert z0 <= compacted.wall_position[0, TOP] <= z0 * (1.0 + 1e-15)
    np.testing.assert_array_equal(compacted.wall_force[0, TOP], 0.0)


def test_top_wall_moves_at_the_compaction_velocity(compacted, settled0, scene0):
    """z(t) = z0 + v t at every sample; the other walls stay where they were; the run lasts
    `duration`."""
    c = scene0.compact
    t, z = compacted.time, compacted.wall_position[:, TOP]
    z0 = (settled0.state["position"][:, 2] + settled0.state["radius"]).max()
    np.testing.assert_allclose(z, z0 + c.velocity * t, rtol=0, atol=1e-15)
    assert len(t) == int(round(c.duration / c.sample_interval)) + 1
    assert abs(t[-1] - c.duration) <= 0.5 * compacted.dt
    for w, label in enumerate(WALL_LABELS[:5]):
        expected = scene0.box.bound(label)
        np.testing.assert_array_equal(compacted.wall_position[:, w], expected)
    # the wall has been pressed into the top particle: it is pushed upwards
    assert compacted.wall_force[-1, TOP, 2] > 0


def test_vertical_strain_equals_wall_travel_over_height(scene0, settled0, tmp_path):
    """compaction.nc: vertical_strain(t) = v t / H0 with H0 the initial top wall height; at the
    end v duration / H0."""
    settled = tmp_path / "settled.nc"
    datasets.write(datasets.settle_dataset(settled0), settled, "settle",
                   parameters(scene0, "settle"))
    out = tmp_path / "compaction.nc"
    simulation.run_compact(scene0, settled, out)
    ds = datasets.open_dataset(out, "compact")
    c = scene0.compact
    t = ds["time"].values
    h0 = ds["top_wall_z"].values[0] - scene0.box.lower[2]
    z0 = (settled0.state["position"][:, 2] + settled0.state["radius"]).max()
    assert z0 <= h0 <= z0 * (1.0 + 1e-15)     # touching, to the ulps of the kernels' rounding
    strain = ds["vertical_strain"].values
    np.testing.assert_allclose(strain, c.velocity * t / h0, rtol=1e-9, atol=1e-15)
    assert math.isclose(strain[-1], c.velocity * c.duration / h0,
                        rel_tol=compacted_dt_tol(ds, c.duration))
    assert strain[-1] < 0                                     # compression is negative


# ------------------------------------------------------------------ a settling continued


def _same_settle(a, b):
    """Two SettleResults equal bit for bit: state, series, snapshots, dt."""
    assert a.state.keys() == b.state.keys()
    for k in a.state:
        np.testing.assert_array_equal(a.state[k], b.state[k], err_msg=k)
    for k in ("time", "kinetic_energy", "translational_energy"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert a.snapshots.keys() == b.snapshots.keys() and a.dt == b.dt
    for t in a.snapshots:
        assert a.snapshots[t][0] == b.snapshots[t][0]
        np.testing.assert_array_equal(a.snapshots[t][1], b.snapshots[t][1])


@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_a_settling_continued_from_an_earlier_stop_is_the_uninterrupted_one(friction):
    """A settling whose rule stops after another's (here a lower threshold on the total
    energy after one on the translational) continues that one's end and is the run from the
    start bit for bit: state, energy series and snapshots."""
    early = make_scene(friction, settle={"kinetic_energy_threshold": 1e-4,
                                         "energy": "translational"})
    late = make_scene(friction)
    assert late.settle.stops_after(early.settle) and not early.settle.stops_after(late.settle)
    first = runs.settle(early, keep=True)
    continued = runs.settle(late, start=first.end)
    fresh = runs.settle(late)
    assert fresh.time[-1] > first.time[-1] + 0.1          # it did continue
    assert first.end is not None and fresh.end is None
    _same_settle(continued, fresh)


def test_a_continued_settling_done_where_the_other_stopped_stops_there():
    """A lower threshold that the other's trailing window already meets: the run from the
    start stops where the other did, and so does the continued one (it takes no step)."""
    early = make_scene(0.3, settle={"kinetic_energy_threshold": 1e-4, "energy": "translational"})
    first = runs.settle(early, keep=True)
    w = early.settle.window_samples
    reached = max(first.translational_energy[-w - 1:])
    late = make_scene(0.3, settle={"kinetic_energy_threshold": (reached + 1e-4) / 2,
                                   "energy": "translational"})
    assert late.settle.stops_after(early.settle)
    fresh = runs.settle(late)
    assert fresh.time[-1] == first.time[-1]
    _same_settle(runs.settle(late, start=first.end), fresh)
