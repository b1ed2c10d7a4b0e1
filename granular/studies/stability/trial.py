"""Running a case of the suite: with dt auto (the guard on), with a too-large explicit dt
(refused as a scene value), and with that dt forced past the check through the stage runner
(the guard stops it; the last good state is kept and no output written).

Units: SI (s, J); energy growth is relative to the largest kinetic + elastic energy.
"""

import math
import os
import tempfile
import time

import numpy as np

from ...engine.status import InstabilityError, SimulationError
from ...io import datasets
from ...model.timestep import TimeStepError
from ...pipeline import params, simulation
from .cases import ESCALATE, FACTOR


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
    except InstabilityError as err:
        rec["auto_outcome"] = f"stopped by the guard ({err.failure.status.label})"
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

        def forced(dt=dt, holder=holder):      # this iteration's dt and holder
            eng = holder["engine"] = c.engine(dt=dt)
            eng.run(c.duration, c.sample_interval or min(0.01, c.duration / 50.0))
            return eng

        rec.update(dt_forced=dt, forced_factor=f)
        try:
            eng = simulation.guarded(c.scene, "trajectory", out, (), forced)
            datasets.write(datasets.state_dataset(eng.full_state()), out, "trajectory",
                           params.parameters(c.scene, "trajectory"),
                           title="forced run: final state",
                           code=params.stage_code("study-stability-cases"))
            rec.update(forced_stopped=0, forced_guard="none", forced_message="",
                       forced_time=eng.time, forced_max_overlap=eng.max_overlap_seen)
            stopped = False
        except SimulationError as err:
            msg = str(err).replace(folder + os.sep, "")      # the temporary folder goes
            eng = holder.get("engine")
            fail = err.failure         # the guard's Failure; None for a stop of another kind
            rec.update(forced_stopped=1, forced_guard=fail.status.label if fail else "other",
                       forced_message=msg, forced_time=fail.time if fail else math.nan,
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
