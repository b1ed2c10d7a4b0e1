"""The tangential law's variants (``contact.tangential``; docs/physics.md, "Tangential law
variants") on one contact against their closed forms, the default law unchanged bit for bit,
and the scene key's refusals.

A sphere pressed on the floor (or on a second sphere) at a fixed overlap is sheared at a
constant tangential velocity by calling the force kernel step after step with that
kinematics prescribed (the position is not integrated), so the history grows by ``v dt`` a
step and every number below follows from the law's definition: with the contact stiffness
``k``, the cap ``c`` and the dashpot ``d = gamma_t m_ij v``,

- sticking, the force is ``-(k x + d)`` after a shear ``x``: its slope is ``-k``;
- it slides once ``k x + d > c`` (the dashpot counts toward the cap) or ``k x > c`` (it does
  not), and then ``|F_t| = c``;
- reversed after sliding, the spring goes from ``s0`` (``c``, or ``c - d`` when spring and
  dashpot are held at the cap together) down to where it slides the other way, ``d - c``
  (dashpot in the cap) or ``-c`` (not): over ``(2c - d)/k``, ``2(c - d)/k`` or ``2c/k``.
"""

import numpy as np
import pytest

from granular.engine import contact, state
from granular.engine.engine import Engine
from granular.model import generate
from granular.model.scene import (
    DEFAULT_TANGENTIAL,
    TANGENTIAL_PRESETS,
    Scene,
    SceneError,
    Tangential,
)

from scenes import packing

R = 0.03              # m
H = 1.0e-3            # m, the overlap
V = 0.1               # m/s, the shear velocity
DT = 1.0e-5           # s
E, NU, G = 3.0e5, 0.3, 1.1e5
RHO, GAMMA_N, GAMMA_T, MU = 500.0, 60.0, 30.0, 0.3
KN = 2.0 / 3.0 * E / (1.0 - NU * NU)       # the law's constants from the paper's Eq. 5
KT = 8.0 / 3.0 * G / (2.0 - NU)
MASS = RHO * 4.0 / 3.0 * np.pi * R ** 3


def _scene(tangential, where, alpha=1.0):
    """One sphere on the floor (``where`` "wall") or two spheres one above the other
    ("pair"), overlapping by H, no gravity; ``tangential`` None leaves the key out."""
    if where == "wall":
        pos, walls = [[0.5, 0.5, R - H]], ["z_min"]
    else:
        pos, walls = [[0.5, 0.5, 0.5], [0.5, 0.5, 0.5 + 2 * R - H]], []
    contact_ = {"friction": MU, "alpha": alpha, "damping_normal": GAMMA_N,
                "damping_tangential": GAMMA_T}
    if tangential is not None:
        contact_["tangential"] = tangential
    return Scene.from_mapping({
        "particles": {"explicit": {"position": pos, "radius": R, "overlap_tolerance": 0.1},
                      "total_mass": None},
        "material": {"density": RHO, "youngs_modulus": E, "poisson_ratio": NU,
                     "shear_modulus": G},
        "contact": contact_, "box": {"lower": [0, 0, 0], "upper": [1, 1, None], "walls": walls},
        "gravity": [0, 0, 0], "integrator": {"dt": DT}, "guard": {"max_energy_jump": None}})


def _shear(tangential, velocities, where="wall", vn=0.0, alpha=1.0):
    """Drive the contact: a step of each tangential velocity (m/s, along x) of
    ``velocities`` with the normal velocity ``vn`` (m/s, along the normal; > 0 separates).
    Returns the tangential force on the sheared sphere (N, x), its history's x and the
    normal force (N), one of each a step."""
    sc = _scene(tangential, where, alpha)
    eng = Engine(sc, generate.particles(sc))
    p, nl, w, law = eng.particles, eng.neighbours, eng.walls, eng.law
    rec = state.records(0)
    ft, xi, fn = [], [], []
    for v in velocities:
        p.vel[:] = 0.0
        p.omega[:] = 0.0
        p.vel[0] = (v, 0.0, -vn if where == "pair" else vn)   # pair: i = 0 is below j = 1
        contact.forces(p, nl, w, law, DT, True, rec)
        hist = w.xi[0, 0] if where == "wall" else nl.xi[0]
        ft.append(p.force[0, 0])
        xi.append(hist[0])
        fn.append(abs(p.force[0, 2]))
    return np.array(ft), np.array(xi), np.array(fn)


def _constants(where, alpha=1.0, ratio=None):
    """``(k, m_ij, fe)``: the contact's tangential stiffness (N/m), reduced mass (kg) and
    elastic normal force (N) from the definitions."""
    r_ij, m_ij = (R, MASS) if where == "wall" else (R / 2, MASS / 2)
    secant = KN * r_ij if alpha == 1.0 else KN * np.sqrt(r_ij * H)
    k = KT * np.sqrt(r_ij * H) if ratio is None else ratio * secant
    return k, m_ij, secant * H


VARIANTS = {
    "granular": ("granular", None, True),
    "lammps": ("lammps", None, True),
    "liggghts": ("liggghts", None, False),
    "yade": ("yade", None, False),
    "ratio": ({"preset": "lammps", "stiffness": "ratio", "stiffness_ratio": 0.2}, 0.2, True),
    "elastic": ({"cap": "elastic", "dashpot_in_cap": False}, None, False),
}
"""name: (contact.tangential, stiffness ratio, whether the dashpot counts toward the cap)."""


@pytest.mark.parametrize("where", ["wall", "pair"])
@pytest.mark.parametrize("alpha", [1.0, 1.5])
@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_sticking_slope_and_sliding_onset(name, alpha, where):
    """From rest, the force grows with slope -k (Mindlin's kt sqrt(R_ij h), or the ratio
    times the normal secant stiffness), offset by the dashpot, and slides at the shear the
    variant's rule gives, at |F_t| = mu F_n."""
    tangential, ratio, in_cap = VARIANTS[name]
    k, m_ij, fe = _constants(where, alpha, ratio)
    c, d = MU * fe, GAMMA_T * m_ij * V
    onset = (c - d) / k if in_cap else c / k
    n = int(1.5 * onset / (V * DT))
    ft, xi, fn = _shear(tangential, [V] * n, where, alpha=alpha)
    np.testing.assert_allclose(fn, fe, rtol=1e-12)
    steps = np.arange(1, n + 1)
    stick = steps * V * DT < onset - 2 * V * DT
    np.testing.assert_allclose(ft[stick], -(k * steps[stick] * V * DT + d), rtol=1e-9)
    np.testing.assert_allclose(np.diff(ft[stick]) / (V * DT), -k, rtol=1e-6)
    sliding = np.flatnonzero(np.isclose(-ft, c, rtol=1e-12, atol=0.0))
    assert abs(sliding[0] + 1 - onset / (V * DT)) <= 1.0     # the first step past the onset
    assert np.all(np.isclose(-ft[sliding[0]:], c, rtol=1e-12))


@pytest.mark.parametrize("name, s0, turn", [
    ("granular", "c", "2c - d"), ("lammps", "c - d", "2c - 2d"), ("liggghts", "c", "2c"),
    ("yade", "c", "2c")])
def test_stick_slip_cycle(name, s0, turn):
    """Slid forward, then reversed: while sliding forward the spring is held at ``s0``; back
    it sticks until it has gone the closed form's ``turn`` over k, then slides at +c."""
    tangential = VARIANTS[name][0]
    k, m_ij, fe = _constants("wall")
    c, d = MU * fe, GAMMA_T * m_ij * V
    forward = int(2.0 * c / k / (V * DT))
    back = int(3.0 * c / k / (V * DT))
    ft, xi, _ = _shear(tangential, [V] * forward + [-V] * back)
    spring = {"c": c, "c - d": c - d}[s0]
    np.testing.assert_allclose(k * xi[forward - 1], spring, rtol=1e-12)
    np.testing.assert_allclose(ft[forward - 1], -c, rtol=1e-12)
    x_turn = {"2c - d": 2 * c - d, "2c - 2d": 2 * c - 2 * d, "2c": 2 * c}[turn] / k
    after = ft[forward:]
    again = np.flatnonzero(np.isclose(after, c, rtol=1e-12, atol=0.0))
    assert abs(again[0] + 1 - x_turn / (V * DT)) <= 1.0
    assert np.all(np.isclose(after[again[0]:], c, rtol=1e-12))
    # sticking back, the force is the spring and the dashpot, which now pushes forward
    stick = slice(0, again[0] - 1)
    np.testing.assert_allclose(after[stick], -k * xi[forward:][stick] + d, rtol=1e-9,
                               atol=1e-12 * c)


@pytest.mark.parametrize("cap, rule", [("total", lambda fe, fn: abs(fn)),
                                       ("elastic", lambda fe, fn: abs(fe)),
                                       ("repulsive", lambda fe, fn: max(fn, 0.0))])
@pytest.mark.parametrize("vn", [-0.05, 3.0])
def test_the_cap_takes_the_variants_normal_force(cap, rule, vn):
    """Sheared past sliding while approaching (vn < 0: the dashpot adds to the normal force)
    or separating fast (the total normal force pulls): the sliding force is mu times the
    elastic force, the total's magnitude, or the total's repulsive part."""
    k, m_ij, fe = _constants("wall")
    fn = fe - GAMMA_N * m_ij * vn
    assert (fn < 0) == (vn > 0)                     # the fast separation pulls
    n = int(2.5 * MU * fe / k / (V * DT))
    ft, _, fnormal = _shear({"cap": cap, "dashpot_in_cap": False}, [V] * n, vn=vn)
    np.testing.assert_allclose(fnormal, abs(fn), rtol=1e-12)
    np.testing.assert_allclose(-ft[-1], MU * rule(fe, fn), rtol=1e-12, atol=1e-15)


def _turned(tangential, xi):
    """The history after one step of a resting pair whose stored history is ``xi``."""
    sc = _scene(tangential, "pair")
    eng = Engine(sc, generate.particles(sc))
    p, nl, w = eng.particles, eng.neighbours, eng.walls
    nl.xi[0] = xi
    p.vel[:] = 0.0
    contact.forces(p, nl, w, eng.law, DT, True, state.records(0))
    return nl.xi[0].copy()


def test_the_history_is_turned_keeping_its_length_or_projected():
    """A stored history off the tangent plane (normal z): rotate_keep_length gives a tangent
    vector of the old length along the old one's tangent part, project its tangent part."""
    xi = np.array([3e-6, 4e-6, 5e-6])
    kept = _turned("granular", xi)
    projected = _turned("liggghts", xi)
    tangent = np.array([3e-6, 4e-6, 0.0])
    np.testing.assert_allclose(projected, tangent, rtol=1e-12, atol=1e-22)
    np.testing.assert_allclose(kept, tangent * np.linalg.norm(xi) / 5e-6, rtol=1e-12,
                               atol=1e-22)


def test_the_stored_energy_takes_the_variants_stiffness():
    """The energy guard's spring energy is k |xi|^2 / 2 with the variant's k."""
    for tangential, ratio in (("granular", None),
                              ({"stiffness": "ratio", "stiffness_ratio": 0.5}, 0.5)):
        sc = _scene(tangential, "wall")
        eng = Engine(sc, generate.particles(sc))
        base = contact.elastic_energy(eng.particles, eng.neighbours, eng.walls, eng.law)
        eng.walls.xi[0, 0] = (1e-4, 2e-4, 0.0)
        e = contact.elastic_energy(eng.particles, eng.neighbours, eng.walls, eng.law)
        k = _constants("wall", ratio=ratio)[0]
        np.testing.assert_allclose(e - base, 0.5 * k * 5e-8, rtol=1e-9)


# -- the default law, bit for bit --------------------------------------------------------

@pytest.mark.parametrize("spelling", ["granular", {"preset": "granular"},
                                      {"cap": "total", "rescale": "spring"}])
def test_the_default_law_is_todays_bit_for_bit(spelling):
    """The key left out and the default given in any spelling: one law, and a frictional
    packing run 300 steps to the same bits; the kernel's general variant path, forced with
    today's fields, gives today's forces to rounding."""
    assert Scene.from_mapping({"contact": {"tangential": spelling}}).contact.tangential \
        == DEFAULT_TANGENTIAL == Tangential()
    out = []
    for t in (None, spelling):
        sc, p = packing(friction=0.3)
        if t is not None:
            sc = sc.updated({"contact": {"tangential": t}})
        eng = Engine(sc, p)
        assert not eng.law.variant
        eng.run(300 * eng.dt, 100 * eng.dt)
        out.append(eng.full_state())
    for k, v in out[0].items():
        if isinstance(v, np.ndarray):
            assert v.tobytes() == out[1][k].tobytes(), k
    sc, p = packing(friction=0.3)
    eng = Engine(sc, p)
    rng = np.random.default_rng(5)
    eng.neighbours.xi[:] = rng.normal(0.0, 1e-5, eng.neighbours.xi.shape)
    eng.walls.xi[:] = rng.normal(0.0, 1e-5, eng.walls.xi.shape)
    runs = []
    for law in (eng.law, eng.law._replace(variant=True)):
        part = eng.particles._replace(force=np.zeros_like(eng.particles.pos),
                                      torque=np.zeros_like(eng.particles.pos))
        nl, w = eng.neighbours._replace(xi=eng.neighbours.xi.copy()), \
            eng.walls._replace(xi=eng.walls.xi.copy(), force=np.zeros_like(eng.walls.force))
        contact.forces(part, nl, w, law, eng.dt, True, state.records(0))
        runs.append((part.force, part.torque, w.force, nl.xi, w.xi))
    scale = np.abs(runs[0][0]).max()
    for a, b in zip(*runs):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * max(np.abs(a).max(), 1e-300))
    assert scale > 0


# -- the scene key ------------------------------------------------------------------------

def test_presets_expand_and_fields_override_them():
    t = Scene.from_mapping({"contact": {"tangential": {"preset": "yade", "stiffness": "ratio",
                                                       "stiffness_ratio": 0.25}}})
    assert t.contact.tangential == Tangential(cap="repulsive", dashpot_in_cap=False,
                                              stiffness="ratio", stiffness_ratio=0.25)
    assert TANGENTIAL_PRESETS["lammps"].preset == "lammps"
    sc = Scene.from_mapping({"contact": {"tangential": "lammps"}})
    assert sc.updated({"contact": {"tangential": {"preset": "yade"}}}).contact.tangential \
        == TANGENTIAL_PRESETS["yade"]          # a mapping replaces the law, preset and all
    assert Scene.from_mapping(sc.to_mapping()) == sc


@pytest.mark.parametrize("value, key, says", [
    ("lamps", "contact.tangential", "preset (granular, lammps, liggghts, yade)"),
    (3, "contact.tangential", "preset (granular, lammps, liggghts, yade)"),
    ({"cap": "elastc"}, "contact.tangential.cap", "total"),
    ({"caps": "total"}, "contact.tangential.caps", "did you mean 'cap'"),
    ({"history": "rotate"}, "contact.tangential.history", "must be rotate_keep_length"),
    ({"stiffness": "ratio"}, "contact.tangential.stiffness", "needs"),
    ({"stiffness_ratio": 0.3}, "contact.tangential.stiffness_ratio", "only taken with"),
    ({"stiffness": "ratio", "stiffness_ratio": 0}, "contact.tangential.stiffness_ratio",
     "> 0"),
    ({"rescale": "total", "dashpot_in_cap": False}, "contact.tangential.rescale",
     "use rescale: spring")])
def test_bad_values_are_refused_naming_key_value_and_rule(value, key, says):
    with pytest.raises(SceneError) as e:
        Scene.from_mapping({"contact": {"tangential": value}})
    msg = str(e.value)
    assert f"scene key '{key}'" in msg and says in msg


def test_lammps_refuses_the_variants_it_has_not():
    base = {"integrator": {"scheme": "verlet"}, "engine": {"name": "lammps"}}
    for ok in ("granular", "lammps"):
        Scene.from_mapping({**base, "contact": {"tangential": ok}})
    for bad in ("liggghts", "yade", {"preset": "lammps", "cap": "elastic"}):
        with pytest.raises(SceneError, match="contact.tangential.*tangential mindlin"):
            Scene.from_mapping({**base, "contact": {"tangential": bad}})


def test_the_default_stays_out_of_the_parameters():
    """A scene of today's law has the parameters (and so the dataset ids) it had before the
    key existed; a variant's name it, and a rule rebuilds the scene from them."""
    from granular.pipeline.params import parameters, scene_from_params
    ours = Scene.from_mapping({"name": "a", "contact": {"friction": 0.3}})
    for stage in ("generate", "settle", "compact"):
        assert "tangential" not in parameters(ours, stage)["contact"]
        assert parameters(ours, stage) == parameters(
            ours.updated({"contact": {"tangential": "granular"}}), stage)
    other = ours.updated({"contact": {"tangential": "liggghts"}})
    p = parameters(other, "settle")
    assert p["contact"]["tangential"]["history"] == "project"
    assert scene_from_params(p, "a") == other
    assert scene_from_params(parameters(ours, "settle"), "a") == ours
