"""Stability suite: scenes that stress the numerics, each run with ``dt: auto`` and with a
deliberately too large explicit time step (issue 5, item 2).

Units: SI (s, m, kg, J); overlaps are fractions of the smaller radius of a contact; energy
growth is relative to the energy scale S, the largest kinetic + elastic energy of the run.

For every case (:func:`cases`):

``auto``
    the scene with ``dt: auto`` runs for its duration with the engine's guard on. Recorded:
    whether it finished (stable) or the guard stopped it (the message), the largest overlap,
    and the energy behaviour: the balance ``B = kinetic + elastic + gravitational potential
    - work of the moving walls`` (:meth:`granular.simulate.Engine.energies`), which no
    source can raise, sampled through the run; ``energy_growth = max_t (B(t) - B(0))/S``.
    Without a source B may only fall (damping, friction) or stay (undamped, frictionless).
``refused``
    the scene with an explicit ``integrator.dt`` of ``FACTOR`` times its stability bound is
    refused by :class:`granular.timestep.TimeStepError`; recorded: the message, and whether
    it names the bound (``stability bound`` and its value).
``forced``
    the same dt forced past the check (``Engine(scene, particles, dt=...)``), run as a
    workflow stage runs: through :func:`granular.stages._run`, which on a guard stop keeps
    the last good state in ``<out>.lastgood.nc`` and writes no output. Recorded: whether the
    guard stopped it, which guard (energy jump, overlap, non-finite), when, the message (it
    names the time, the particle, the overlap or energy jump and a suggested dt), that no
    output file was written, and that the kept state reads back with finite values only.

The deep column (:func:`deep_column_case`, N = 20 000 by default) settles for a short time
only (its N and duration are parameters); its largest overlap is where the weight of the
column loads the bottom.

:func:`suite_dataset` collects the records over a ``case`` dimension; :func:`markdown`
writes the table from that dataset only.
"""

import math
import os
import tempfile
import time
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from .. import datasets, generate, simulate, stages
from ..scene import Scene
from ..timestep import TimeStepError, law_coefficients, time_scales

FACTOR = 3.0
"""The too-large explicit dt of every case: this many times its stability bound."""
ESCALATE = (3.0, 10.0, 30.0)
"""Factors tried in turn for the forced run until the guard stops it: the bound is
conservative for frictional and stiff scenes (the tangential stiffness is taken at an
overlap of guard.max_overlap_fraction), so 3 x may still run stably."""

_PACKING = {
    "particles": {"count": 24, "total_mass": None, "radius_min": 0.030, "radius_max": 0.035,
                  "cell_size": 0.1},
    "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.3, 0.2, None],
            "walls": ["x_min", "x_max", "y_min", "y_max", "z_min"]},
    "contact": {"friction": 0.3},
    "checkpoint": {"interval": None},
}
R = 0.03


def _merge(a, b):
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


@dataclass
class StabilityCase:
    """A scene of the suite: ``group`` (stiffness, impact, damping, friction, radii, count,
    column, walls), a one-line ``description``, the ``scene``, the run's ``duration`` (s),
    an optional ``particles()`` factory (default: the scene's own particles), a wall to
    place and drive before the run (``(label, velocity)``) and the overlap the closed form
    expects (fraction of the radius; NaN if none)."""
    name: str
    group: str
    description: str
    scene: Scene
    duration: float
    particles: callable = None
    wall: tuple = None
    expected_overlap: float = math.nan
    sample_interval: float = None
    meta: dict = field(default_factory=dict)

    def make_particles(self):
        return self.particles() if self.particles is not None else generate.particles(self.scene)

    def engine(self, scene=None, dt=None, max_energy_jump=None):
        p = self.make_particles()
        walls = simulate.walls_of_state(p) if "wall_labels" in p else None
        eng = simulate.Engine(scene or self.scene, p, walls, dt=dt,
                              max_energy_jump=max_energy_jump)
        if self.wall is not None:
            eng.place_wall(*self.wall)
        return eng

    def bound(self):
        p = self.make_particles()
        return time_scales(self.scene, p["position"], p["velocity"], p["radius"],
                           p["mass"]).bound


def _scene(overrides, name):
    return Scene.from_mapping(_merge(_merge(_PACKING, overrides), {"name": name}))


def _explicit_scene(position, radius, velocity, name, **sections):
    m = {"box": {"walls": []}, "gravity": [0.0, 0.0, 0.0], "checkpoint": {"interval": None},
         "name": name}
    m.update(sections)
    m["particles"] = {"explicit": {"position": np.asarray(position, float).tolist(),
                                   "velocity": np.asarray(velocity, float).tolist(),
                                   "radius": radius, "overlap_tolerance": 1e-3}}
    return Scene.from_mapping(m)


def hooke_peak_overlap(material, m_ij, r_ij, gamma_n, v):
    """Largest overlap (m) of a damped linear impact at approach speed ``v``:
    ``h_max = v/w0 exp(-zeta/sqrt(1-zeta^2) atan(sqrt(1-zeta^2)/zeta))`` (underdamped)."""
    k = law_coefficients(material)[0] * r_ij
    w0 = math.sqrt(k / m_ij)
    zeta = gamma_n / (2.0 * w0)
    if zeta == 0.0:
        return v / w0
    if zeta >= 1.0:
        return math.nan
    s = math.sqrt(1.0 - zeta * zeta)
    return v / w0 * math.exp(-zeta / s * math.atan(s / zeta))


def _impact(target, speed, name):
    gap = 0.001
    contact = {"alpha": 1, "friction": 0.0, "damping_normal": 60.0}
    if target == "wall":
        sc = _explicit_scene([[0.2, 0.3, R + gap]], R, [[0.0, 0.0, -speed]], name,
                             box={"lower": [0.0, 0.0, 0.0], "upper": [0.7, 0.6, None],
                                  "walls": ["z_min"]}, contact=contact)
    else:
        sc = _explicit_scene([[0.1, 0.2, 0.3], [0.1 + 2 * R + gap, 0.2, 0.3]], R,
                             [[0.5 * speed, 0.0, 0.0], [-0.5 * speed, 0.0, 0.0]], name,
                             contact=contact)
    m = sc.material.density * 4.0 / 3.0 * math.pi * R ** 3
    m_ij, r_ij = (m, R) if target == "wall" else (0.5 * m, 0.5 * R)
    expected = hooke_peak_overlap(sc.material, m_ij, r_ij, 60.0, speed) / R
    where = "a sphere against the floor" if target == "wall" else "two spheres head-on"
    return StabilityCase(name, "impact", f"{where} at {speed:g} m/s (paper material, Hooke, "
                         f"gamma_n = 60 1/s, no gravity)", sc, 0.05, expected_overlap=expected,
                         sample_interval=5e-4)


def _ratio_particles(scene):
    """48 spheres on the grid of ``scene`` with radii spread geometrically over 1:10."""
    def make():
        p = generate.particles(scene)
        rng = np.random.default_rng(3)
        radius = rng.permutation(np.geomspace(0.0035, 0.035, len(p["radius"])))
        p["radius"] = radius
        p["mass"] = scene.material.density * 4.0 / 3.0 * np.pi * radius ** 3
        return p
    return make


def _settled_packing(scene):
    """The packing of ``scene`` settled for 1 s (cached), as a state dict."""
    cache = {}

    def make():
        if "state" not in cache:
            eng = simulate.Engine(scene, generate.particles(scene))
            eng.run(1.0, 0.01)
            cache["state"] = eng.full_state()
        return dict(cache["state"])
    return make


def cases(duration=0.5):
    """The suite's scenes (excluding the deep column): stiffness from the paper's
    E = 0.3 MPa to glass; impact speeds 0.1-20 m/s against a wall and between spheres; no
    damping and overdamped contacts; mu = 0, 1, 10; radius ratio 1:10; N = 1 and 2; a wall
    driven fast into a settled packing. The packings (24 paper spheres falling about 0.3 m
    into a 0.3 x 0.2 m box, mu = 0.3) run for ``duration`` (s)."""
    out = []
    paper = Scene.from_mapping({})
    m_mean = paper.material.density * 4.0 / 3.0 * math.pi * 0.0325 ** 3
    w0 = math.sqrt(law_coefficients(paper.material)[0] * 0.0325 / m_mean)
    for name, young, nu, rho, text in (
            ("stiffness_paper", 3.0e5, 0.30, 500.0, "paper: E = 0.3 MPa, nu = 0.3, rho = 500"),
            ("stiffness_30MPa", 3.0e7, 0.30, 500.0, "E = 30 MPa, nu = 0.3, rho = 500"),
            ("stiffness_3GPa", 3.0e9, 0.30, 500.0, "E = 3 GPa, nu = 0.3, rho = 500"),
            ("stiffness_glass", 7.0e10, 0.22, 2500.0, "glass: E = 70 GPa, nu = 0.22, rho = 2500")):
        material = {"youngs_modulus": young, "poisson_ratio": nu, "density": rho,
                    "shear_modulus": young / (2.0 * (1.0 + nu))}
        out.append(StabilityCase(name, "stiffness", f"packing settling, {text}",
                                 _scene({"material": material}, name), duration))
    for target in ("wall", "pair"):
        for speed in (0.1, 1.0, 5.0, 20.0):
            out.append(_impact(target, speed, f"impact_{target}_{speed:g}mps"))
    out.append(StabilityCase("undamped", "damping", "packing settling, gamma_n = gamma_t = 0, "
                             "mu = 0 (conservative: B constant)",
                             _scene({"contact": {"friction": 0.0, "damping_normal": 0.0,
                                                 "damping_tangential": 0.0}}, "undamped"),
                             duration))
    for zeta in (5.0, 20.0):
        gamma = 2.0 * zeta * w0
        out.append(StabilityCase(f"overdamped_zeta{zeta:g}", "damping",
                                 f"packing settling, gamma_n = {gamma:.0f} 1/s "
                                 f"({zeta:g} x critical)",
                                 _scene({"contact": {"damping_normal": gamma}},
                                        f"overdamped_zeta{zeta:g}"), duration))
    for mu in (0.0, 1.0, 10.0):
        out.append(StabilityCase(f"friction_mu{mu:g}", "friction",
                                 f"packing settling, mu = {mu:g}",
                                 _scene({"contact": {"friction": mu}}, f"friction_mu{mu:g}"),
                                 duration))
    sc = _scene({"particles": {"count": 48, "radius_min": 0.0035, "radius_max": 0.035}},
                "radius_ratio_10")
    out.append(StabilityCase("radius_ratio_10", "radii", "48 spheres, radii 3.5-35 mm "
                             "(ratio 1:10) in one packing, mu = 0.3", sc, duration,
                             particles=_ratio_particles(sc)))
    one = _scene({"particles": {"count": 1}}, "single_sphere")
    out.append(StabilityCase("single_sphere", "count", "N = 1: a sphere dropped 0.02 m onto "
                             "the floor, mu = 0.3", one, duration))
    two = _scene({"particles": {"count": 2, "max_speed": 0.0}, "box": {"upper": [0.1, 0.1, None]}},
                 "two_spheres")
    out.append(StabilityCase("two_spheres", "count", "N = 2: two spheres stacked in a "
                             "0.1 m column, falling onto the floor", two, duration))
    packing = _scene({}, "fast_wall")
    out.append(StabilityCase("fast_wall", "walls", "settled packing compacted by the top wall "
                             "at 0.5 m/s for 0.04 s (the walls do work)", packing, 0.04,
                             particles=_settled_packing(packing), wall=("z_max", -0.5),
                             sample_interval=1e-3))
    return out


def deep_column_case(count=20000, duration=1.0, footprint=(0.7, 0.6), cell=0.0705):
    """The deep column: ``count`` paper spheres (radii 30-35 mm, density 500) on a tight
    grid of ``cell`` (m) over the paper's ``footprint`` (m), frictionless (the whole weight
    reaches the floor), settling for ``duration`` (s)."""
    name = f"deep_column_N{count}"
    sc = Scene.from_mapping({
        "name": name,
        "particles": {"count": count, "total_mass": None, "radius_min": 0.030,
                      "radius_max": 0.035, "cell_size": cell},
        "box": {"lower": [0.0, 0.0, 0.0], "upper": [footprint[0], footprint[1], None],
                "walls": ["x_min", "x_max", "y_min", "y_max", "z_min"]},
        "contact": {"friction": 0.0},
        "checkpoint": {"interval": None}})
    per_layer = math.floor(footprint[0] / cell + 1e-9) * math.floor(footprint[1] / cell + 1e-9)
    height = math.ceil(count / per_layer) * cell
    return StabilityCase(name, "column", f"deep column: N = {count} on a {cell:g} m grid, "
                         f"{height:.1f} m tall over {footprint[0]:g} x {footprint[1]:g} m, "
                         f"mu = 0, settling for {duration:g} s", sc, duration,
                         sample_interval=0.01, meta={"height": height})


# ---------------------------------------------------------------------------- running


def _guard_kind(message):
    for key, kind in (("energy jump", "energy jump"), ("overlap", "overlap"),
                      ("non-finite", "non-finite")):
        if key in message:
            return kind
    return "other"


def _finite_file(path):
    """True when every value of the state in ``path`` is finite (wall positions: of the
    walls present; an absent wall's is NaN by the dataset contract)."""
    ds = datasets.open_dataset(path)
    present = ds["wall_present"].values.astype(bool) if "wall_present" in ds else None
    for name, v in ds.data_vars.items():
        if not np.issubdtype(v.dtype, np.number):
            continue
        values = v.values
        if name == "wall_position" and present is not None:
            values = values[present]
        if not np.isfinite(values).all():
            return False
    return True


def run_auto(c):
    """Run ``c`` with dt auto: a record dict (see the module docstring)."""
    rec = {}
    try:
        eng = c.engine()
    except TimeStepError as err:          # pragma: no cover - auto never exceeds the bound
        return {"auto_outcome": f"refused: {err}", "auto_stable": 0}
    e0 = eng.energies()
    rec["n_particles"] = eng.n
    rec["dt_auto"] = eng.dt
    b = [e0["balance"]]
    s = [e0["kinetic"] + e0["elastic"]]
    w = [0.0]

    def sample(e):
        en = e.energies()
        b.append(en["balance"])
        s.append(en["kinetic"] + en["elastic"])
        w.append(en["wall_work"])

    every = c.sample_interval or min(0.01, c.duration / 50.0)
    t0 = time.perf_counter()
    try:
        eng.run(c.duration, every, sample)
        rec["auto_outcome"] = "stable"
        rec["auto_stable"] = 1
        rec["auto_message"] = ""
    except simulate.InstabilityError as err:
        rec["auto_outcome"] = f"stopped by the guard ({_guard_kind(str(err))})"
        rec["auto_stable"] = 0
        rec["auto_message"] = str(err)
    rec["auto_run_time"] = time.perf_counter() - t0
    rec["auto_time"] = eng.time
    scale = max(s)
    rec["energy_scale"] = scale
    rec["energy_growth"] = (max(b) - b[0]) / scale if scale > 0 else 0.0
    rec["energy_change"] = (b[-1] - b[0]) / scale if scale > 0 else 0.0
    rec["wall_work"] = w[-1]
    rec["guard_growth"] = eng.max_energy_growth
    rec["max_overlap"] = eng.max_overlap_seen
    return rec


def run_too_large(c, folder, factor=FACTOR, escalate=ESCALATE):
    """The explicit dt of ``factor`` times the bound: refused as a scene value; then forced
    past the check and run as a stage (last good state kept, no output on failure), at the
    ``escalate`` factors in turn until the guard stops it."""
    bound = c.bound()
    dt = factor * bound
    rec = {"dt_bound": bound}
    try:
        c.engine(scene=c.scene.updated({"integrator": {"dt": dt}}))
        rec.update(refused=0, refusal_message="", names_bound=0)
    except TimeStepError as err:
        msg = str(err)
        rec.update(refused=1, refusal_message=msg,
                   names_bound=int("stability bound" in msg and f"{bound:.4g}" in msg))
    ran = []
    for k, f in enumerate(sorted(set((factor,) + tuple(escalate)))):
        if f < factor:
            continue
        dt = f * bound
        out = os.path.join(folder, f"{c.name}_{k}.nc")
        holder = {}

        def forced():
            eng = holder["engine"] = c.engine(dt=dt)
            eng.run(c.duration, c.sample_interval or min(0.01, c.duration / 50.0))
            return eng

        rec.update(dt_forced=dt, forced_factor=f)
        try:
            eng = stages._run(c.scene, "trajectory", out, (), forced)
            datasets.write(datasets.state_dataset(eng.full_state()), out, "trajectory",
                           stages.parameters(c.scene, "trajectory"),
                           title="forced run: final state")
            rec.update(forced_stopped=0, forced_guard="none", forced_message="",
                       forced_time=eng.time, forced_max_overlap=eng.max_overlap_seen)
            stopped = False
        except simulate.SimulationError as err:
            msg = str(err).replace(folder + os.sep, "")      # the temporary folder goes
            eng = holder.get("engine")
            fail = getattr(eng, "failure", None) or {}
            rec.update(forced_stopped=1, forced_guard=_guard_kind(msg), forced_message=msg,
                       forced_time=fail.get("time", math.nan),
                       forced_max_overlap=eng.max_overlap_seen if eng is not None else math.nan)
            stopped = True
        lastgood = os.path.splitext(out)[0] + ".lastgood.nc"
        rec["output_written"] = int(os.path.exists(out))
        rec["output_finite"] = int(_finite_file(out)) if os.path.exists(out) else 1
        rec["lastgood_written"] = int(os.path.exists(lastgood))
        rec["lastgood_finite"] = int(_finite_file(lastgood)) if os.path.exists(lastgood) else 0
        if stopped:
            break
        ran.append(f)
    rec["forced_stable_factors"] = " ".join(f"{f:g}" for f in ran)
    return rec


def run_case(c, folder=None, factor=FACTOR):
    """Every record of case ``c`` (auto, refused, forced) as one dict."""
    rec = {"case": c.name, "group": c.group, "description": c.description,
           "duration": c.duration, "expected_overlap": c.expected_overlap}
    rec.update(run_auto(c))
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        rec.update(run_too_large(c, tmp, factor))
    return rec


_FIELDS = {
    "group": ("", "group of the case"),
    "description": ("", "the scene"),
    "n_particles": ("1", "number of particles"),
    "duration": ("s", "simulated time of the runs"),
    "dt_auto": ("s", "time step chosen by dt: auto"),
    "dt_bound": ("s", "stability bound of the scene's stiffest single contact"),
    "dt_forced": ("s", "the too-large explicit time step of the (last) forced run"),
    "forced_factor": ("1", "its factor over the stability bound"),
    "forced_stable_factors": ("", "smaller factors whose forced runs ran to the end"),
    "auto_outcome": ("", "outcome of the dt: auto run"),
    "auto_stable": ("1", "1 when the dt: auto run finished without the guard"),
    "auto_message": ("", "the guard's message, if it stopped the dt: auto run"),
    "auto_time": ("s", "simulated time reached by the dt: auto run"),
    "auto_run_time": ("s", "wall-clock time of the dt: auto run"),
    "max_overlap": ("1", "largest overlap over the smaller radius (dt: auto run)"),
    "expected_overlap": ("1", "largest overlap over the radius of the closed form (impacts)"),
    "energy_scale": ("J", "largest kinetic + elastic energy of the dt: auto run"),
    "energy_growth": ("1", "largest rise of B = KE + elastic + potential - wall work above its "
                           "initial value, over the energy scale"),
    "energy_change": ("1", "final change of B over the energy scale (negative: dissipated)"),
    "wall_work": ("J", "work done by the moving walls on the particles"),
    "guard_growth": ("1", "largest rise of B above its running minimum over the scale (guard)"),
    "refused": ("1", "1 when the scene with the too-large explicit dt was refused"),
    "refusal_message": ("", "the TimeStepError message"),
    "names_bound": ("1", "1 when the refusal names the stability bound and its value"),
    "forced_stopped": ("1", "1 when the guard stopped the forced too-large-dt run"),
    "forced_guard": ("", "which guard stopped it: energy jump, overlap, non-finite, none"),
    "forced_time": ("s", "simulated time at which the forced run stopped or ended"),
    "forced_max_overlap": ("1", "largest overlap of the forced run over the smaller radius"),
    "forced_message": ("", "the guard's message of the forced run"),
    "output_written": ("1", "1 when the forced run wrote its output file"),
    "output_finite": ("1", "1 when every written output value is finite"),
    "lastgood_written": ("1", "1 when the forced run kept its last good state"),
    "lastgood_finite": ("1", "1 when the kept last good state is finite throughout"),
}


def suite_dataset(records, factor=FACTOR):
    """The suite's records over a ``case`` dimension."""
    data = {}
    for k, (units, long_name) in _FIELDS.items():
        values = [r.get(k, "" if isinstance(records[0].get(k), str) else math.nan)
                  for r in records]
        is_str = any(isinstance(v, str) for v in values)
        arr = np.array([str(v) for v in values], dtype=object) if is_str else np.array(values, float)
        attrs = {"long_name": long_name} | ({"units": units} if units else {})
        data[k] = xr.Variable(("case",), arr, attrs)
    ds = xr.Dataset(data, coords={"case": np.array([r["case"] for r in records], dtype=object)})
    ds.attrs["too_large_factor"] = factor
    return ds


def _g(x, fmt=".3g"):
    try:
        return "-" if not np.isfinite(x) else format(x, fmt)
    except TypeError:
        return str(x)


def markdown(ds):
    """The suite's table (Markdown) from its dataset: every case with its outcome."""
    factor = ds.attrs.get("too_large_factor", FACTOR)
    lines = [
        "# Stability suite",
        "",
        f"Each scene runs with `dt: auto` (guard on), then with an explicit dt of {factor:g} x "
        f"its stability bound: refused as a scene value (TimeStepError), and forced past the "
        f"check through the stage runner (no output on a guard stop; last good state kept), "
        f"at {', '.join(f'{x:g}' for x in ESCALATE)} x the bound in turn until the guard "
        f"stops it (the bound is conservative where friction or stiffness make the overlaps "
        f"small: the tangential stiffness is taken at the guard's largest overlap). "
        f"Overlaps are fractions of the smaller radius; energy growth is the largest rise of "
        f"B = kinetic + elastic + gravitational potential - work of the moving walls above "
        f"its initial value, over the largest kinetic + elastic energy (no source can raise "
        f"B); 'final' is B's final change on the same scale (negative: dissipated).",
        "",
        "| case | N | dt auto (s) | bound (s) | dt: auto outcome | max overlap | expected | "
        "energy growth | final | too-large dt refused (names bound) | forced run (x bound) | "
        "stopped at (s) | output | last good state |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for k, name in enumerate(ds["case"].values.astype(str)):
        v = {f: ds[f].values[k] for f in _FIELDS}
        refused = ("yes" if v["refused"] == 1 else "no") + (" (yes)" if v["names_bound"] == 1
                                                            else " (no)")
        forced = (f"{_g(v['forced_factor'])} x: stopped, {v['forced_guard']}"
                  if v["forced_stopped"] == 1 else f"{_g(v['forced_factor'])} x: ran to the end")
        if v["forced_stable_factors"]:
            forced += f" ({v['forced_stable_factors']} x: ran to the end)"
        output = ("none written" if v["output_written"] == 0 else
                  ("written, finite" if v["output_finite"] == 1 else "written, NON-FINITE"))
        good = ("kept, finite" if v["lastgood_finite"] == 1 else
                ("kept, NON-FINITE" if v["lastgood_written"] == 1 else "-"))
        lines.append(
            f"| {name} | {_g(v['n_particles'], '.0f')} | {_g(v['dt_auto'])} | {_g(v['dt_bound'])} "
            f"| {v['auto_outcome']} | {_g(v['max_overlap'])} | {_g(v['expected_overlap'])} "
            f"| {_g(v['energy_growth'], '.2e')} | {_g(v['energy_change'], '.2e')} | {refused} "
            f"| {forced} | {_g(v['forced_time'], '.4g')} | {output} | {good} |")
    lines += ["", "## Scenes", ""]
    lines += [f"- {n}: {d}" for n, d in zip(ds["case"].values.astype(str),
                                             ds["description"].values.astype(str))]
    msgs = [(n, m) for n, m in zip(ds["case"].values.astype(str),
                                   ds["auto_message"].values.astype(str)) if m]
    if msgs:
        lines += ["", "## Guard messages of dt: auto runs", ""]
        lines += [f"- {n}: {m}" for n, m in msgs]
    examples = [(n, m) for n, m in zip(ds["case"].values.astype(str),
                                       ds["forced_message"].values.astype(str)) if m][:3]
    if examples:
        lines += ["", "## Examples of the forced runs' messages", ""]
        lines += [f"- {n}: {m}" for n, m in examples]
    refusal = [m for m in ds["refusal_message"].values.astype(str) if m][:1]
    if refusal:
        lines += ["", "## Example of a refusal", "", f"- {refusal[0]}"]
    return "\n".join(lines) + "\n"


def run_suite(out, duration=0.5, factor=FACTOR, names=None):
    """Write the suite's records (``stability_cases.nc``)."""
    selected = [c for c in cases(duration) if names is None or c.name in names]
    records = [run_case(c, os.path.dirname(os.path.abspath(out)), factor) for c in selected]
    return datasets.write(suite_dataset(records, factor), out, "study-stability",
                          {"duration": duration, "factor": factor,
                           "cases": [c.name for c in selected]},
                          title="stability suite: the cases")


def run_column(out, count=20000, duration=1.0, factor=FACTOR):
    """Write the deep column's record (``deep_column.nc``)."""
    c = deep_column_case(count, duration)
    rec = run_case(c, os.path.dirname(os.path.abspath(out)), factor)
    return datasets.write(suite_dataset([rec], factor), out, "study-stability",
                          {"count": count, "duration": duration, "factor": factor},
                          title="stability suite: the deep column")


def run_table(inputs, out_nc, out_md):
    """Write ``stability.nc`` (every case of ``inputs``) and its table ``stability.md``."""
    loaded = [datasets.open_dataset(f, "study-stability") for f in inputs]
    merged = xr.concat(loaded, dim="case")
    for v in merged.variables.values():
        v.encoding = {}
    merged.attrs = {"too_large_factor": loaded[0].attrs.get("too_large_factor", FACTOR)}
    datasets.write(merged, out_nc, "study-stability-table", {},
                   [d.attrs["dataset_id"] for d in loaded], title="stability suite")
    written = datasets.open_dataset(out_nc, "study-stability-table")
    with datasets.atomic_path(out_md) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(markdown(written))
    return written
