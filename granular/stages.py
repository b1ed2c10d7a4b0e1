"""Stages as file-to-file steps: what the command line and the workflow's rule scripts call.

Each stage reads its parent dataset (if any), runs, and writes its own dataset atomically
with provenance (:mod:`granular.datasets`). A stage that fails writes no output; when a run
was stopped by the guard or ran out of time, its last good state goes to
``<out stem>.lastgood.nc`` beside the output, for inspection.
"""

import os

from . import datasets, generate

# The engine and numba are imported by the stages that simulate only: a job that draws a
# figure or writes spheres does not pay for them (0.35-0.45 s of its start-up).


def __getattr__(name):
    """``set_threads`` and ``threads`` of :mod:`granular.parallel` (a rule script's
    ``stages.set_threads(snakemake.threads)``), imported when first asked for."""
    if name in ("set_threads", "threads"):
        from . import parallel
        return getattr(parallel, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

# The scene sections each stage depends on (its dataset id hashes exactly these).
STAGE_SECTIONS = {
    "generate": ("particles", "material", "box"),
    "settle": ("particles", "material", "contact", "box", "gravity", "integrator", "settle",
               "guard"),
    "compact": ("material", "contact", "gravity", "integrator", "compact", "guard"),
    "trajectory": ("particles", "material", "contact", "box", "gravity", "integrator", "guard"),
}


def parameters(scene, stage, **extra):
    """The parameters of ``stage`` taken from ``scene`` (a JSON-able dict)."""
    m = scene.to_mapping()
    p = {k: m[k] for k in STAGE_SECTIONS[stage]}
    p.update(extra)
    return p


def _threads_noted(ds):
    """``ds`` with the kernels' thread count as the attribute ``kernel_threads``: runs on
    different counts differ by the order of floating-point summation (granular.parallel)."""
    from .parallel import threads
    return ds.assign_attrs(kernel_threads=threads())


def _lastgood_path(out):
    stem, _ = os.path.splitext(os.fspath(out))
    return stem + ".lastgood.nc"


def _keep_last_good(err, scene, stage, out, parents):
    if err.last_good is not None and "contact_first" in err.last_good:
        path = _lastgood_path(out)
        datasets.write(datasets.state_dataset(err.last_good), path, stage + "-failed",
                       parameters(scene, stage), parents,
                       title=f"granular {stage}: last good state of a failed run")
        return path
    return None


def _load_state(path, stage):
    ds = datasets.open_dataset(path, stage)
    return datasets.state_from_dataset(ds), ds.attrs["dataset_id"]


def run_generate(scene, out):
    """Write ``initial.nc``: the generated (or explicit) particles and their contacts."""
    from . import simulate
    eng = simulate.Engine(scene, generate.particles(scene))
    return datasets.write(datasets.state_dataset(eng.full_state()), out, "generate",
                          parameters(scene, "generate"), title=f"{scene.name}: initial state")


def _run(scene, stage, out, parents, fn):
    from . import simulate
    try:
        return fn()
    except simulate.SimulationError as err:
        kept = _keep_last_good(err, scene, stage, out, parents)
        if kept:
            raise simulate.SimulationError(f"{err} Last good state written to {kept}.",
                                           err.last_good) from None
        raise


def checkpoint_for(scene, stage, out, parents):
    """The checkpoint of a stage writing ``out``: ``<out>.checkpoint.npz``, keyed by the
    stage's dataset id (its parameters and parents), every ``checkpoint.interval``."""
    from .checkpoint import Checkpoint
    return Checkpoint(os.fspath(out) + ".checkpoint.npz",
                      datasets.dataset_id(stage, parameters(scene, stage), parents),
                      scene.checkpoint.interval)


def _checkpointed(scene, stage, out, parents, fn, write):
    """Run ``fn(checkpoint)`` and ``write(result)``; the checkpoint is removed once the
    output is written or the run has failed for good, and kept when the process is killed
    or interrupted (Ctrl-C), for the rerun to resume from."""
    from . import simulate
    ckpt = checkpoint_for(scene, stage, out, parents)
    try:
        result = _run(scene, stage, out, parents, lambda: fn(ckpt))
    except simulate.SimulationError:
        ckpt.remove()
        raise
    did = write(result)
    ckpt.remove()
    return did


def run_settle(scene, out, initial=None, progress_every=5.0):
    """Write ``settled.nc`` from ``initial`` (a state file) or from freshly generated
    particles, resuming from ``<out>.checkpoint.npz`` when a killed run left one."""
    from . import simulate
    parents, particles = (), None
    if initial is not None:
        particles, pid = _load_state(initial, ("generate",))
        parents = (pid,)
    return _checkpointed(
        scene, "settle", out, parents,
        lambda ck: simulate.settle(scene, particles, progress_every, ck),
        lambda result: datasets.write(_threads_noted(datasets.settle_dataset(result)), out, "settle",
                                      parameters(scene, "settle"), parents,
                                      title=f"{scene.name}: settled state"))


def run_compact(scene, settled, out, progress_every=5.0):
    """Write ``compaction.nc`` from a settled state file."""
    from . import simulate
    state, pid = _load_state(settled, ("settle",))
    return _checkpointed(
        scene, "compact", out, (pid,),
        lambda ck: simulate.compact(scene, state, progress_every, ck),
        lambda result: datasets.write(_threads_noted(datasets.compaction_dataset(result)), out, "compact",
                                      parameters(scene, "compact"), (pid,),
                                      title=f"{scene.name}: compaction by the moving wall"))


def run_trajectory(scene, out, duration, interval, initial=None, progress_every=5.0):
    """Write a trajectory file: the full state every ``interval`` (s) for ``duration`` (s)."""
    from . import simulate
    parents, particles = (), generate.particles(scene)
    if initial is not None:
        particles, pid = _load_state(initial, ("generate", "settle", "compact"))
        parents = (pid,)
    frames, dt = _run(scene, "trajectory", out, parents,
                      lambda: simulate.trajectory(scene, particles, duration, interval,
                                                    progress_every))
    ds = datasets.trajectory_dataset(frames)
    ds["dt"] = ((), dt, {"units": "s", "long_name": "time step"})
    return datasets.write(_threads_noted(ds), out, "trajectory",
                          parameters(scene, "trajectory", duration=duration, interval=interval),
                          parents, title=f"{scene.name}: trajectory")


def scene_from_params(params, name):
    """The scene of a workflow rule from its ``params`` (the stage's sections, as given by
    :func:`parameters`); sections a stage does not use keep their defaults."""
    from .scene import Scene
    return Scene.from_mapping({**params, "name": name})


def log_to(path):
    """Send stderr (so tracebacks too) and the ``granular`` logger (progress lines included)
    to the log file ``path``: the first line of every rule script."""
    import logging
    import sys
    sys.stderr = open(path, "w", buffering=1)
    log = logging.getLogger("granular")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s", "%H:%M:%S"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)


def run_spheres(state_file, out, spacing, radius):
    """Write ``spheres.nc``: representative spheres of ``radius`` (m) on a lattice of
    ``spacing`` (m) through the final state of ``state_file`` (settled or compaction)."""
    from . import spheres, stress
    state, pid = _load_state(state_file, ("settle", "compact"))
    axes, index, centres, measured = spheres.lattice(state, spacing, radius)
    lower, upper = stress.box_bounds(state)
    return datasets.write(datasets.spheres_dataset(axes, index, centres, radius, measured,
                                                   lower, upper),
                          out, "spheres", {"spacing": spacing, "radius": radius}, (pid,),
                          title="representative spheres")


def run_field(spheres_file, out, spacing):
    """Write ``field.nc``: the sphere stresses interpolated by 3-D cubic splines onto a grid
    of about ``spacing`` (m) from wall to wall, with principal stresses and directions."""
    import numpy as np

    from . import field
    ds = datasets.open_dataset(spheres_file, "spheres")
    axes = [ds[f"lattice_{a}"].values for a in "xyz"]
    lattice = np.zeros(tuple(len(a) for a in axes) + (3, 3))
    ix = ds["lattice_index"].values
    lattice[ix[:, 0], ix[:, 1], ix[:, 2]] = ds["stress"].values
    grid = field.grid_for_box(ds["box_lower"].values, ds["box_upper"].values, spacing)
    out_ds = field.field_dataset(*axes, lattice, *grid)
    return datasets.write(out_ds, out, "field", {"spacing": spacing},
                          (ds.attrs["dataset_id"],), title="stress field by cubic splines")


def run_sweep_summary(compaction_files, out, friction, count, seed):
    """Write a sweep's ``summary.nc`` from its cases' compaction files (same order as the
    coordinates ``friction``, ``count``, ``seed``)."""
    from . import sweeps
    loaded = [datasets.open_dataset(f, "compact") for f in compaction_files]
    ds = sweeps.summarise(loaded, friction, count, seed)
    return datasets.write(ds, out, "sweep-summary",
                          {"friction": list(friction), "count": list(count), "seed": list(seed)},
                          [d.attrs["dataset_id"] for d in loaded], title="sweep summary")


def run_paper_reference(values_yaml, out):
    """Write ``paper_reference.nc``: the values the paper reports, from its YAML transcription."""
    import yaml

    from . import tables
    with open(values_yaml, encoding="utf-8") as fh:
        values = yaml.safe_load(fh)
    return datasets.write(tables.reference_dataset(values), out, "paper-reference",
                          {"file": os.path.basename(values_yaml), "values": values},
                          title="values reported by Balevicius & Markauskas (2007)")


def run_stress_table(scenes, reference_file, out_csv, out_md):
    """Write the paper's comparison table (csv and Markdown); ``scenes`` maps a scene name to
    ``(compaction file, reference case)``."""
    from . import tables
    ref = datasets.open_dataset(reference_file, "paper-reference")
    table = tables.stress_table({name: (datasets.open_dataset(f, "compact"), case)
                                 for name, (f, case) in scenes.items()}, ref)
    with datasets.atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    with datasets.atomic_path(out_md) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(tables.markdown(table))
