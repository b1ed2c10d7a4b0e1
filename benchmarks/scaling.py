"""Throughput and memory of the DEM step against N: the paper's material in a box scaled with N.

    python benchmarks/scaling.py [--counts 2000 8000 32000 128000 512000] [--threads 1 2]
                                 [--friction 0 0.3] [--particle-steps 2e7] [--steps S]
                                 [--repeats 5] [--order copies|layers|shuffled]

For every friction, particle count and thread count, runs Gear-5 at dt = 1e-4 s from a
settled state and prints one JSON line per case (the thread counts of a friction and
particle count are measured together, in one process):
``{"case", "N", "copies", "threads", "numba_threads", "steps", "dt", "seconds",
"particle_steps_per_s", "each_particle_steps_per_s", "speedup", "round_speedups",
"peak_bytes_per_particle",
"engine_bytes_per_particle", "input_bytes_per_particle", "rebuilds"}``, saved under
benchmarks/results/ (``record.py``).

The settled state. Settling N = 512 000 particles from a generation column would take hours,
so the state is built cheaply from the paper's settled packing (N = 1980 in the 0.7 x 0.6 m
box: ``results/paper_mu{mu}/settled.nc`` when the workflow has made it, else settled here
once, about a minute): ``nx x ny`` copies of it side by side in x and y, copy (a, b) shifted
by ``(a L_x, b L_y, 0)``, inside one box whose x and y walls are moved out to ``nx L_x`` and
``ny L_y``. Alternate copies are mirrored (copy a in x when a is odd, in y when b is odd,
velocities, spins and tangential displacements with them), so that where two copies meet
every particle that leaned on the removed wall now meets its own mirror image: for the
Hooke law a mirror pair at twice the wall overlap, with half the reduced radius and mass,
pushes exactly as the wall did (normal spring and dashpot), so the packing stays at rest
instead of slumping into the seams (plain shifted copies leave gaps and overlaps there: a
transient of some 3 J of kinetic energy per copy against 0.15 J mirrored). What the seams
lose is the friction of the removed walls (their tangential history is dropped), so the
packing adjusts slightly; pair contacts keep their history, and the outer walls theirs. The
result is a dense, contact-rich state of ``1980 nx ny`` particles with the settled packing's
coordination (4.4 list pairs and 3.3 contacts a particle), a stand-in for a settled state,
not one. The copies are ``nx = ny`` = 1, 2, 4, 8, 16 for the counts 2 000 ... 512 000
(N = 1980, 7920, 31 680, 126 720, 506 880: the nearest square number of copies).

Timing. Each friction and particle count runs in a fresh process: the kernels come from
numba's cache (warmed on a tiny scene first), the engine is built on the tiled state, runs
20 warm-up steps, then ``--repeats`` (5) rounds, each timing one segment of ``steps`` steps
per thread count, the thread counts in turn (in reverse order every other round), by the
wall clock (by default ``--particle-steps / N`` steps, at least 40; ``--steps`` fixes the
count for every case), list rebuilds included. ``seconds`` and ``particle_steps_per_s`` are
a thread count's fastest segment (the machine is shared: the others,
``each_particle_steps_per_s``, show what other work took), ``rebuilds`` counts the rebuilds
of its segments. ``speedup`` is the fastest segment of one thread over that of this count,
both from the same process and the same rounds: interleaving keeps a slow spell of the
machine from falling on one thread count only (separate processes gave speed-ups 10 %
apart from one run to the next). ``round_speedups`` are the same ratio round by round (each
round's one-thread segment over this count's, adjacent in time): how far the speed-up moves
with the machine. On this project's two vCPUs of 2026-12-17 loops bound by latency
ran 1.87-2.04x on two threads every time, loops bound by throughput (integer or L1 load
streams) 1.23-2.00x from one repetition to the next (``benchmarks/cores.py``, three runs).
The engine runs on through the segments (a settled
packing: the state hardly changes). Threads: ``granular.engine.parallel.set_threads`` with the
segment's count (1 runs the serial kernels; the OpenMP pool is started first, so every
count runs on the same layer).

Order (``--order``, :func:`reorder`): the tiled state as it is (``copies``, each copy a block
of nearby particles), in the layer order of one large generated box (``layers``), or
shuffled (the worst case); the line's ``order`` says which.

Memory, by the resident set size (the kernel's peak-RSS mark, which is what
``resource.getrusage(RUSAGE_SELF).ru_maxrss`` reports: ``VmHWM``, reset just before the
engine is built so that earlier peaks do not hide it). ``peak_bytes_per_particle`` is that
peak, at the end of the run (of all its thread counts: the same figure on each of their
lines), minus the resident set size just before the engine was built, over N: the engine
(state, Gear derivatives, neighbour list, contact history, last-good copies, per-thread
accumulators) and every temporary of its construction and of the run,
list rebuilds included. The input state handed to the engine (built by the caller, here
the tiling; ``input_bytes_per_particle``, its arrays' size) is not in it.
``engine_bytes_per_particle`` is the size of the distinct arrays the engine holds at the end.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

DT = 1e-4
WARMUP_STEPS = 20
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
COPIES = {2000: 1, 8000: 2, 32000: 4, 128000: 8, 512000: 16}

sys.path.insert(0, HERE)
from paper_state import settled_state  # noqa: E402
from record import Record  # noqa: E402


def _scene(mu):
    from granular.model.scene import Scene
    return Scene.from_mapping({"contact": {"friction": mu},
                               "integrator": {"scheme": "gear5", "dt": DT}})


def tile(state, nx, ny):
    """``nx x ny`` mirrored copies of a settled state side by side in x and y (see the module
    docstring): a state dict with positions, velocities, radii, masses, the walls of the
    enlarged box and the contacts' tangential displacements."""
    from granular.model.scene import WALL_LABELS
    labels = list(state["wall_labels"])
    wpos = dict(zip(labels, np.asarray(state["wall_position"], dtype=float)))
    lo = np.array([wpos["x_min"], wpos["y_min"], 0.0])
    size = np.array([wpos["x_max"] - wpos["x_min"], wpos["y_max"] - wpos["y_min"], 0.0])
    n0 = len(state["radius"])
    first, second = state["contact_first"], state["contact_second"]
    xi = state["tangential_displacement"]
    pair = second >= 0
    parts = {k: [] for k in ("position", "velocity", "angular_velocity", "radius", "mass",
                             "contact_first", "contact_second", "tangential_displacement")}
    for c, (a, b) in enumerate((a, b) for a in range(nx) for b in range(ny)):
        # copy (a, b) is mirrored in x when a is odd and in y when b is odd, then shifted
        flip = np.array([a % 2 == 1, b % 2 == 1, False])
        sign = np.where(flip, -1.0, 1.0)
        local = state["position"] - lo
        local = np.where(flip, size - local, local)
        parts["position"].append(lo + local + np.array([a, b, 0]) * size)
        parts["velocity"].append(state["velocity"] * sign)
        # angular velocity is a pseudovector: a mirror in x flips its y and z components
        parts["angular_velocity"].append(state["angular_velocity"] * sign * np.prod(sign))
        parts["radius"].append(state["radius"])
        parts["mass"].append(state["mass"])
        # wall contacts survive on the outer walls only; a mirror swaps min and max
        label = {}
        for lb in WALL_LABELS:
            axis = "xyz".index(lb[0])
            physical = lb
            if flip[axis]:
                physical = lb[0] + ("_max" if lb.endswith("min") else "_min")
            index = (a, b, 0)[axis]
            last = (nx - 1, ny - 1, 0)[axis]
            outer = (axis == 2 or (physical.endswith("min") and index == 0)
                     or (physical.endswith("max") and index == last))
            label[-1 - WALL_LABELS.index(lb)] = ((-1 - WALL_LABELS.index(physical)) if outer
                                                 else None)
        new_second = np.array([s + c * n0 if s >= 0 else (label[s] if label[s] is not None else 0)
                               for s in second], dtype=np.int64)
        keep = pair | np.array([s < 0 and label[s] is not None for s in second], dtype=bool)
        parts["contact_first"].append(first[keep] + c * n0)
        parts["contact_second"].append(new_second[keep])
        parts["tangential_displacement"].append(xi[keep] * sign)
    out = {k: np.concatenate(v) for k, v in parts.items()}
    wpos["x_max"] = wpos["x_min"] + nx * size[0]
    wpos["y_max"] = wpos["y_min"] + ny * size[1]
    out["wall_labels"] = labels
    out["wall_position"] = np.array([wpos[lb] for lb in labels])
    out["wall_velocity"] = np.zeros((len(labels), 3))
    out["time"] = 0.0
    return out


ORDERS = ("copies", "layers", "shuffled")


def reorder(state, order, seed=0):
    """The tiled state with its particles in ``order``: ``copies`` as :func:`tile` makes it
    (copy after copy, each a block of nearby particles), ``layers`` sorted as one large
    generated box holds them (in horizontal layers of one diameter, bottom up, each by y then
    x, so a particle's partners above and below are a layer apart in memory) or ``shuffled``
    (a random permutation, the worst case). The contacts' indices follow their particles."""
    n = len(state["radius"])
    pos = state["position"]
    if order == "copies":
        return state
    if order == "layers":
        d = 2.0 * float(state["radius"].max())
        perm = np.lexsort((pos[:, 0], np.floor(pos[:, 1] / d), np.floor(pos[:, 2] / d)))
    elif order == "shuffled":
        perm = np.random.default_rng(seed).permutation(n)
    else:
        raise ValueError(f"--order {order!r}: one of {ORDERS}")
    new_index = np.empty(n, dtype=np.int64)
    new_index[perm] = np.arange(n)
    out = dict(state)
    for k in ("position", "velocity", "angular_velocity", "radius", "mass"):
        out[k] = np.ascontiguousarray(state[k][perm])
    second = state["contact_second"]
    out["contact_first"] = new_index[state["contact_first"]]
    out["contact_second"] = np.where(second >= 0, new_index[np.maximum(second, 0)], second)
    return out


def _status_kib(field):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise KeyError(field)


def _reset_peak():
    """Reset the kernel's peak-RSS mark (Linux >= 4.0); False when not allowed."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def _engine_bytes(eng):
    """Bytes of the distinct arrays an engine holds (its state, list, history, last-good
    copies). An array is counted by the array that owns its memory; one that numba allocated
    (the list and the history: its owner is numba's memory record, not an array) by the
    largest view of it the engine holds, so a list's unused tail (at most an eighth) is left
    out."""
    size = {}

    def add(x):
        if isinstance(x, np.ndarray):
            while isinstance(x.base, np.ndarray):
                x = x.base
            key = id(x if x.base is None else x.base)
            size[key] = max(size.get(key, 0), x.nbytes)
        elif isinstance(x, dict):
            for v in x.values():
                add(v)
        elif isinstance(x, (tuple, list)):
            for v in x:
                add(v)
    add(list(vars(eng).values()))
    return sum(size.values())


def _warm_kernels(mu):
    """Load (or compile, on a cold cache) the kernels on a tiny explicit scene."""
    from granular.engine.engine import Engine
    from granular.model import generate
    from granular.model.scene import Scene
    pos = [[0.1 * i, 0.0, 0.05 + 0.001 * i] for i in range(4)]
    scene = Scene.from_mapping({"particles": {"explicit": {"position": pos, "radius": 0.052,
                                                          "overlap_tolerance": 0.1}},
                                "box": {"lower": [-1, -1, 0], "upper": [1, 1, None],
                                        "walls": ["z_min"]},
                                "contact": {"friction": mu},
                                "integrator": {"scheme": "gear5", "dt": DT}})
    eng = Engine(scene, generate.particles(scene))
    eng.run(5 * DT, 1.0)
    # and an engine from a state with contacts, as the tiled state is (history restored)
    Engine(scene, eng.full_state()).run(5 * DT, 1.0)


def run_case(mu, copies, thread_counts, steps, source_file, order="copies"):
    """One friction and particle count in this process, every thread count in turn; returns
    one JSON-able result per thread count."""
    import gc

    import numba

    from granular.engine.engine import Engine
    from granular.engine.parallel import set_threads
    from granular.engine.walls import WallSet
    set_threads(max(thread_counts))   # the pool and its layer first (see the docstring)
    for t in thread_counts:    # and every kernel run once, before the memory baseline: the
        set_threads(t)         # thread pool's stacks are a fixed cost, not the engine's
        _warm_kernels(mu)
    with np.load(source_file, allow_pickle=False) as f:
        source = {k: f[k] for k in f.files}
    source["wall_labels"] = [str(s) for s in source["wall_labels"]]
    state = reorder(tile(source, copies, copies), order)
    n = len(state["radius"])
    input_bytes = sum(v.nbytes for v in state.values() if isinstance(v, np.ndarray))
    gc.collect()
    base = _status_kib("VmRSS") * 1024
    if not _reset_peak():
        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    scene = _scene(mu)
    eng = Engine(scene, state, WallSet.of_state(state))
    if steps is None:
        steps = max(40, int(round(args_particle_steps / n)))
    times = {t: [] for t in thread_counts}
    rebuilds = {t: 0 for t in thread_counts}
    for t in thread_counts:          # warm-up, and the parallel kernels loaded
        set_threads(t)
        eng.run(WARMUP_STEPS * DT, 1.0)
    for r in range(args_repeats):
        for t in (thread_counts if r % 2 == 0 else thread_counts[::-1]):
            set_threads(t)
            reb0 = eng.n_rebuilds
            t0 = time.perf_counter()
            eng.run(steps * DT, 10.0)
            times[t].append(time.perf_counter() - t0)
            rebuilds[t] += eng.n_rebuilds - reb0
    peak = _status_kib("VmHWM") * 1024
    out = []
    for t in thread_counts:
        seconds = min(times[t])
        out.append({"case": f"gear5-mu{mu:g}", "N": n, "copies": copies * copies,
                    "order": order,
                    "threads": t, "numba_threads": numba.get_num_threads() if t > 1 else 1,
                    "steps": steps, "dt": DT, "seconds": round(seconds, 4),
                    "particle_steps_per_s": round(n * steps / seconds),
                    "each_particle_steps_per_s": [round(n * steps / x) for x in times[t]],
                    "speedup": (round(min(times[1]) / seconds, 3) if 1 in times else None),
                    "round_speedups": ([round(a / b, 3) for a, b in zip(times[1], times[t])]
                                       if 1 in times else None),
                    "peak_bytes_per_particle": round((peak - base) / n),
                    "engine_bytes_per_particle": round(_engine_bytes(eng) / n),
                    "input_bytes_per_particle": round(input_bytes / n),
                    "rebuilds": rebuilds[t]})
    return out


args_particle_steps = 2e7
args_repeats = 5


def main():
    global args_particle_steps, args_repeats
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", type=int, nargs="+", default=sorted(COPIES),
                    help=f"target particle counts, of {sorted(COPIES)}")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--friction", type=float, nargs="+", default=[0.0, 0.3])
    ap.add_argument("--particle-steps", type=float, default=args_particle_steps,
                    help="timed steps per case are this over N (at least 40)")
    ap.add_argument("--steps", type=int, default=None, help="timed steps of every case")
    ap.add_argument("--repeats", type=int, default=args_repeats,
                    help="timed segments of --steps steps each; the fastest is reported")
    ap.add_argument("--order", choices=ORDERS, default="copies",
                    help="the particles' order in memory (see reorder)")
    ap.add_argument("--settled-dir", default=os.path.join(ROOT, "results"))
    ap.add_argument("--case", nargs=4, metavar=("MU", "COPIES", "THREADS", "SOURCE"),
                    help=argparse.SUPPRESS)   # one case, in a child process
    args = ap.parse_args()
    args_particle_steps = args.particle_steps
    args_repeats = args.repeats
    if args.case:
        mu, copies, threads, source = args.case
        for line in run_case(float(mu), int(copies), [int(t) for t in threads.split(",")],
                             args.steps, source, args.order):
            print(json.dumps(line), flush=True)
        return
    with tempfile.TemporaryDirectory() as tmp, Record("scaling") as rec:
        for mu in args.friction:
            state = settled_state(mu, args.settled_dir)
            source = os.path.join(tmp, f"source_mu{mu:g}.npz")
            np.savez(source, **{k: (np.array(v, dtype=str) if k == "wall_labels" else v)
                                for k, v in state.items()
                                if k in ("position", "velocity", "angular_velocity", "radius",
                                         "mass", "contact_first", "contact_second",
                                         "tangential_displacement", "wall_labels",
                                         "wall_position")})
            for count in args.counts:
                cmd = [sys.executable, os.path.abspath(__file__), "--case", str(mu),
                       str(COPIES[count]), ",".join(str(t) for t in args.threads), source,
                       "--particle-steps", str(args.particle_steps),
                       "--repeats", str(args.repeats), "--order", args.order]
                if args.steps is not None:
                    cmd += ["--steps", str(args.steps)]
                res = subprocess.run(cmd, capture_output=True, text=True)
                if res.returncode != 0:
                    rec.line({"case": f"gear5-mu{mu:g}", "copies": COPIES[count] ** 2,
                              "threads": args.threads,
                              "error": res.stderr.strip().splitlines()[-1:]})
                    continue
                for line in res.stdout.strip().splitlines():
                    if line.startswith("{"):
                        rec.line(json.loads(line))


if __name__ == "__main__":
    main()
