"""The paper's compaction at several time steps: each scheme against its own run at a much
smaller step (self-convergence), and the two schemes' references against each other.

Units: SI (s, Pa, N, m); errors are relative. The compaction stage of the paper runs from the
workflow's settled state at ``dt = interval/n`` (so that every run samples at the same
instants) for ``duration`` (0.2 s by default instead of the paper's 1 s, to keep the study
affordable); the errors are the largest difference of sigma_33 (Eq. 1) and of the bottom
reaction over the run relative to their largest magnitude, and the RMS difference of the
final positions relative to the mean radius.
"""

import time

import numpy as np

from ...engine.status import InstabilityError
from ...model.scene import WALL_LABELS
from ...model.timestep import time_scales
from .cases import LIMIT_FRACTION, QUANTITIES, SCHEMES

COMPACTION_FRACTIONS = (0.0025, 0.005, 0.01, 0.02, 0.04, 0.08, 0.16)
"""dt fractions (of the scene's contact period) of the compaction study, below the bound."""
REFERENCE_FRACTION = 0.00125
"""dt fraction of each scheme's reference compaction run (half the finest compared)."""


def compaction_dt(scene, state, fraction):
    """A time step near ``fraction`` of the scene's contact period that divides the
    compaction sample interval (so every run samples at the same instants): ``(dt, the
    fraction it is, the scheme's bound in s)``."""
    ts = time_scales(scene, state["position"], state["velocity"], state["radius"],
                     state["mass"])
    interval = scene.compact.sample_interval
    n = max(1, round(interval / (fraction * ts.contact_period)))
    dt = interval / n
    return dt, dt / ts.contact_period, ts.bound


def _compaction_series(result):
    bottom = -result.wall_force[:, WALL_LABELS.index("z_min"), 2]
    return {"time": result.time, "sigma33": result.stress_eq1[:, 2, 2], "bottom": bottom,
            "position": result.state["position"], "radius": result.state["radius"]}


def compaction_errors(s, ref):
    """Errors of a compaction run's series ``s`` against the reference ``ref``: the largest
    difference of sigma_33 and of the bottom reaction over the run, relative to the largest
    magnitude of the reference's, and the RMS difference of the final positions relative to
    the mean radius."""
    return {
        "sigma33": float(np.abs(s["sigma33"] - ref["sigma33"]).max()
                         / np.abs(ref["sigma33"]).max()),
        "bottom_reaction": float(np.abs(s["bottom"] - ref["bottom"]).max()
                                 / np.abs(ref["bottom"]).max()),
        "positions": float(np.sqrt(((s["position"] - ref["position"]) ** 2).sum(axis=1).mean())
                           / ref["radius"].mean()),
    }


def compaction_rows(scene, state, case_name, schemes=SCHEMES, fractions=COMPACTION_FRACTIONS,
                    duration=0.2, reference_fraction=REFERENCE_FRACTION):
    """The compaction stage of ``scene`` from the settled ``state`` (a state dict), lasting
    ``duration`` (s) instead of ``compact.duration``, at each scheme and dt fraction below
    LIMIT_FRACTION of the scheme's single-contact stability bound. The errors are against
    the same scheme's run at ``reference_fraction`` (self-convergence); a run the guard
    stops (a dense packing is less stable than one contact) is kept with ``stable = 0`` and
    no errors. Returns ``(rows, reference)``: row dicts as :func:`analytic_rows`, and the
    difference of the two schemes' reference runs (by :func:`compaction_errors`)."""
    from ...engine import runs as engine_runs  # numba for the job that runs them only
    rows, refs = [], {}
    for scheme in schemes:
        base = scene.updated({"integrator": {"scheme": scheme}, "compact": {"duration": duration},
                              "checkpoint": {"interval": None}})
        dt, _, bound = compaction_dt(base, state, fractions[0])
        warm = base.updated({"integrator": {"dt": dt},
                             "compact": {"duration": 2 * base.compact.sample_interval}})
        engine_runs.compact(warm, state, progress_every=1e9)     # compile / load numba caches
        runs = {}
        for f in (reference_fraction,) + tuple(fractions):
            dt, actual, bound = compaction_dt(base, state, f)
            if dt >= LIMIT_FRACTION * bound:
                continue
            sc = base.updated({"integrator": {"dt": dt}})
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                result = _compaction_series(engine_runs.compact(sc, state, progress_every=1e9))
            except InstabilityError:
                result = None
            runs[f] = (dt, actual, (time.perf_counter() - t0, time.process_time() - c0),
                       bound, result)
        ref = refs[scheme] = runs.pop(reference_fraction)[4]
        for _f, (dt, actual, (seconds, cpu), bound, s) in runs.items():
            errors = compaction_errors(s, ref) if s is not None else {}
            for q in QUANTITIES["compaction"]:
                rows.append(dict(case=case_name, quantity=q, scheme=scheme, dt_fraction=actual,
                                 dt=dt, value=np.nan, exact=np.nan,
                                 error=errors.get(q, np.nan), run_time=seconds, cpu_time=cpu,
                                 bound_fraction=bound * actual / dt, stable=int(s is not None)))
                if s is not None:
                    last = {"sigma33": s["sigma33"][-1], "bottom_reaction": s["bottom"][-1],
                            "positions": float(np.abs(s["position"] - ref["position"]).max())}
                    first = {"sigma33": ref["sigma33"][-1], "bottom_reaction": ref["bottom"][-1],
                             "positions": 0.0}
                    rows[-1].update(value=float(last[q]), exact=float(first[q]))
    between = (compaction_errors(refs["gear5"], refs["verlet"])
               if {"gear5", "verlet"} <= set(refs) else {})
    return rows, between
