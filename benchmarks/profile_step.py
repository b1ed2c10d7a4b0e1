"""Where a Gear-5 step of the paper scene (N = 1980) spends its time, on one thread.

    python benchmarks/profile_step.py [--friction 0.3 0] [--steps 1000] [--rounds 5]
                                      [--settled-dir results]

From the settled state (``paper_state.py``), in one process, each round times ``--steps``
repetitions of every part in turn, so that the parts compare under the same load:

- ``step``: ``Engine.run`` (the whole step: predictor, forces, corrector, checks);
- ``forces``: the force pass alone (:func:`granular.engine.contact.forces`) at the same
  state, its tangential history kept (``forces-history``: advanced and written back, as in
  a step; restored after);
- ``forces-contacts-only``: the same pass over a list holding only the pairs in touch, the
  bound of what compacting the contacts out of the Verlet list could give (the same forces,
  bit for bit);
- ``integrate``: the corrector with the next step's predictor
  (:func:`granular.engine.integrate._finish_rows`, on a copy of the state).

Prints one JSON line per part: ``{"case", "part", "N", "list_pairs", "contacts",
"us_per_step", "ns_per_contact", "rounds_us"}`` (best round; every round in ``rounds_us``),
saved under benchmarks/results/ (``record.py``).
"""

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from granular.engine import state  # noqa: E402
from granular.engine.contact import forces  # noqa: E402
from granular.engine.engine import Engine  # noqa: E402
from granular.engine.integrate import _finish_rows  # noqa: E402
from granular.engine.walls import WallSet  # noqa: E402
from granular.model.scene import Scene  # noqa: E402

from paper_state import settled_state  # noqa: E402
from record import Record  # noqa: E402

DT = 1e-4


@njit(cache=True)
def _force_passes(n, p, nl, w, law, hist_dt, update_history, rec):
    for _ in range(n):
        forces(p, nl, w, law, hist_dt, update_history, rec)


@njit(cache=True)
def _integrations(n, cfg, frictional, p, nl):
    for _ in range(n):
        _finish_rows(0, p.pos.shape[0], cfg, frictional, True, p, nl)


def contacts_only(p, nl):
    """The list ``nl`` less its pairs apart at ``p.pos``, with their history."""
    n = p.pos.shape[0]
    i = np.repeat(np.arange(n), np.diff(nl.start))
    keep = ((p.pos[i] - p.pos[nl.j]) ** 2).sum(1) < (p.radius[i] + p.radius[nl.j]) ** 2
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(i[keep], minlength=n), out=start[1:])
    xi = nl.xi[keep] if nl.xi.shape[0] else nl.xi
    return nl._replace(start=start, j=np.ascontiguousarray(nl.j[keep]),
                       xi=np.ascontiguousarray(xi))


def profile(mu, steps, rounds, settled_dir):
    """The JSON lines of one friction."""
    s = settled_state(mu, settled_dir)
    scene = Scene.from_mapping({"contact": {"friction": mu},
                                "integrator": {"scheme": "gear5", "dt": DT}})
    eng = Engine(scene, s, WallSet.of_state(s))
    eng.run(50 * DT, 1.0)
    p, law = eng.particles, eng.law
    copy = p._replace(**{f: getattr(p, f).copy() for f in p._fields})
    tiny = eng.stepping._replace(dt=1e-12)      # repeated corrections that leave it finite

    def force_part(n, nl, update):
        w = eng.walls
        kept = [a.copy() for a in (p.force, p.torque, w.force, nl.xi, w.xi)]
        _force_passes(n, p, nl, w, law, DT, update, state.records(0))
        for a, b in zip((p.force, p.torque, w.force, nl.xi, w.xi), kept):
            a[:] = b

    parts = {   # each runs n repetitions of its part
        "step": lambda n: eng.run(n * DT, 1.0),
        "forces": lambda n: force_part(n, eng.neighbours, False),
        "forces-history": lambda n: force_part(n, eng.neighbours, True),
        "forces-contacts-only": lambda n: force_part(n, contacts_only(p, eng.neighbours), False),
        "integrate": lambda n: _integrations(n, tiny, law.frictional, copy, eng.neighbours),
    }
    for run in parts.values():            # compile and warm
        run(1)
    times = {k: [] for k in parts}
    for _ in range(rounds):
        for k, run in parts.items():
            t0 = time.perf_counter()
            run(steps)
            times[k].append((time.perf_counter() - t0) / steps * 1e6)
    n_contacts = len(eng.contacts()["contact_first"])
    for k, us in times.items():
        yield {"case": f"gear5-mu{mu:g}", "part": k, "N": eng.n,
               "list_pairs": int(eng.neighbours.j.shape[0]), "contacts": n_contacts,
               "us_per_step": round(min(us), 1),
               "ns_per_contact": round(min(us) * 1e3 / n_contacts, 2),
               "rounds_us": [round(u, 1) for u in us]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--friction", type=float, nargs="+", default=[0.3, 0.0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--settled-dir", default="results")
    args = ap.parse_args()
    with Record("profile_step") as rec:
        for mu in args.friction:
            for line in profile(mu, args.steps, args.rounds, args.settled_dir):
                rec.line(line)


if __name__ == "__main__":
    main()
