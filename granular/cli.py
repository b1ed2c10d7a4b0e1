"""Command line: ``granular run SCENE.yaml --stage settle --out settled.nc`` and friends.

Data access: ``granular catalog [--results DIR] [--write] [--stale]`` lists the datasets
under a results folder (and writes ``DIR/catalog.csv``; with ``--stale`` only those made by
code other than the installed one); ``granular lineage FILE [--results DIR]`` prints the
chain of datasets a file (or figure) was made from, with their parameters and code; ``granular vtp
STATE.nc OUT.vtp [--walls WALLS.vtp]`` converts a state for ParaView
(:mod:`granular.io.paraview`). ``granular import lammps|liggghts --atoms A --pairs P --scene S
--out OUT.nc`` reads another code's dumps into a state or compaction file
(:mod:`granular.pipeline.imported`; ``--help`` prints the dump lines to paste into a deck).

Progress of a long run (simulated time, steps per second, kinetic energy) goes to the terminal
and, with ``--log FILE``, to a log file as well. Errors in the scene or in an input file are
reported in one line naming the key or file, with exit status 2; a run stopped by the guard or
by settling's time limit exits with status 1 and keeps its last good state.
"""

import argparse
import logging
import os
import sys

from . import __version__
from .io.datasets import DatasetError
from .model.memory import ResourceError
from .model.scene import Scene, SceneError
from .model.timestep import TimeStepError

log = logging.getLogger("granular")


def _setup_logging(logfile, quiet):
    """Attach this run's handlers; returns them so that :func:`main` can detach them."""
    fmt = logging.Formatter("%(asctime)s %(levelname)s %(message)s", "%H:%M:%S")
    handlers = [logging.StreamHandler(sys.stderr)]
    if logfile:
        handlers.append(logging.FileHandler(logfile))
    for h in handlers:
        h.setFormatter(fmt)
        log.addHandler(h)
    log.setLevel(logging.WARNING if quiet else logging.INFO)
    return handlers


def _run(args):
    """``granular run``: the scene checked first; exit status 1 when the guard or settling's
    time limit stops the run."""
    scene = Scene.from_yaml(args.scene)
    from .engine.status import SimulationError  # the engine for this command only
    from .pipeline import simulation as stages
    try:
        _stage(stages, scene, args)
    except SimulationError as err:
        log.error("%s", err)
        return 1
    return 0


def _stage(stages, scene, args):
    if args.threads is not None:
        stages.set_threads(args.threads)
    every = args.progress_every
    if args.stage == "generate":
        did = stages.run_generate(scene, args.out)
    elif args.stage == "settle":
        did = stages.run_settle(scene, args.out, initial=args.from_, progress_every=every)
    elif args.stage == "compact":
        if not args.from_:
            raise SceneError("--stage compact needs --from SETTLED.nc (a settled state)")
        did = stages.run_compact(scene, args.from_, args.out, progress_every=every)
    else:
        if args.duration is None or args.interval is None:
            raise SceneError("--stage trajectory needs --duration S and --interval S")
        did = stages.run_trajectory(scene, args.out, args.duration, args.interval,
                                    initial=args.from_, progress_every=every)
    log.info("wrote %s (dataset_id %s)", args.out, did)


def _installed_code(key):
    """The installed code's fingerprint of ``key`` (a stage, ``figure:<function>``, or a
    failed stage's ``<stage>``); None for a key no code has now."""
    from .pipeline.params import stage_code
    try:
        return stage_code(key).fingerprint
    except KeyError:
        return None


def _catalog(args):
    from .io import catalog
    errors = []
    if args.write:
        rows = catalog.write(args.results, errors=errors)
    else:
        rows = catalog.build(args.results, errors=errors)
    if args.stale:
        rows = catalog.stale(rows, _installed_code)
        print(catalog.format_table(rows, ("path", "stage", "code_of", "code", "installed"))
              if rows else f"no stale datasets under {args.results}: every one was made by "
                           f"the installed code")
    elif rows:
        print(catalog.format_table(rows))
    else:
        print(f"no granular datasets under {args.results}")
    for _path, message in errors:
        print(f"skipped: {message}", file=sys.stderr)
    if args.write:
        log.info("wrote %s (%d datasets)", os.path.join(args.results, catalog.CATALOG_NAME),
                 len(rows))


def _lineage(args):
    from .io import catalog
    chain = catalog.lineage(args.file, args.results)
    print(catalog.format_lineage(chain))


def _vtp(args):
    from .io import paraview
    n = paraview.state_file_to_vtp(args.state, args.out, args.walls)
    log.info("wrote %s (%d particles)%s", args.out, n,
             f" and {args.walls}" if args.walls else "")


def _import(args):
    """``granular import lammps|liggghts``: dumps of a run made elsewhere as a dataset."""
    from .lammps.dumps import DumpError
    from .pipeline.imported import run_import
    scene = Scene.from_yaml(args.scene) if args.scene else Scene.from_mapping({})
    try:
        did = run_import(args.kind, scene, args.atoms, args.pairs, args.out, args.dt)
    except DumpError as err:
        log.error("%s", err)
        return 2
    log.info("wrote %s (dataset_id %s)", args.out, did)
    return 0


def _import_recipes():
    from .lammps import dumps, imports
    return ("The dumps these lines write (paste them into the deck; N the interval in steps, "
            "one fix wall/gran per wall, its id the wall's label: x_min, ..., z_max):\n\n"
            f"LAMMPS:\n{dumps.PAIR_RECIPE}\n{dumps.ATOM_RECIPE}\n"
            "(each wall: fix <wall> all wall/gran granular ... <wall plane> contacts)\n\n"
            f"LIGGGHTS 3.8:\n{imports.LIGGGHTS_PAIR_RECIPE}\n{imports.LIGGGHTS_ATOM_RECIPE}\n\n"
            "One atom dump and one pair dump make a state file (settled.nc's variables); a "
            "series (globs, quoted) makes a compaction file. docs/lammps.md has the details.")


def main(argv=None):
    p = argparse.ArgumentParser(prog="granular", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"granular {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one stage of a scene without Snakemake")
    r.add_argument("scene", help="scene YAML file")
    r.add_argument("--stage", choices=["generate", "settle", "compact", "trajectory"],
                   default="settle")
    r.add_argument("--out", required=True, help="output netCDF file")
    r.add_argument("--from", dest="from_", help="input state file (initial/settled)")
    r.add_argument("--duration", type=float, help="trajectory: simulated time (s)")
    r.add_argument("--interval", type=float, help="trajectory: sampling interval (s)")
    r.add_argument("--log", help="also write progress to this log file")
    r.add_argument("--progress-every", type=float, default=5.0,
                   help="seconds of wall time between progress lines")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    r.add_argument("--threads", type=int, help="kernel threads (default: GRANULAR_THREADS, "
                   "else an explicit NUMBA_NUM_THREADS, else 1; see granular.engine.parallel)")
    c = sub.add_parser("catalog", help="list the datasets under a results folder")
    c.add_argument("--results", default="results", help="results folder (default: results)")
    c.add_argument("--write", action="store_true", help="also write RESULTS/catalog.csv")
    c.add_argument("--stale", action="store_true", help="only the datasets whose code "
                   "fingerprint differs from the installed code's (made by other code)")
    g = sub.add_parser("lineage", help="the datasets a file was made from, with parameters "
                       "and the code (fingerprint, commit) of each")
    g.add_argument("file", help="a granular netCDF file or figure (PNG)")
    g.add_argument("--results", help="results folder to look for parents in (default: the "
                   "nearest folder above FILE with a catalog.csv, else FILE's grandparent)")
    v = sub.add_parser("vtp", help="convert a state file to VTK PolyData for ParaView")
    v.add_argument("state", help="state file (initial.nc, settled.nc, compaction.nc)")
    v.add_argument("out", help="output .vtp file")
    v.add_argument("--walls", help="also write the box walls (quads) to this .vtp file")
    m = sub.add_parser("import", help="another code's run (LAMMPS, LIGGGHTS dumps) as a "
                       "dataset", epilog=_import_recipes(),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    m.add_argument("kind", choices=["lammps", "liggghts"], help="the code that wrote the dumps")
    m.add_argument("--atoms", required=True,
                   help="atom dump (custom), or a quoted glob of a series")
    m.add_argument("--pairs", required=True,
                   help="pair dump (local), or a quoted glob of a series")
    m.add_argument("--scene", help="scene YAML file: the box, its walls and the law (default: "
                   "the paper's)")
    m.add_argument("--out", required=True, help="output netCDF file")
    m.add_argument("--dt", type=float, help="time step (s), for dumps without ITEM: TIME")
    args = p.parse_args(argv)
    handlers = _setup_logging(getattr(args, "log", None), getattr(args, "quiet", False))
    try:
        status = {"run": _run, "catalog": _catalog, "lineage": _lineage, "vtp": _vtp,
                  "import": _import}[args.command](args)
    except (SceneError, TimeStepError, DatasetError, ResourceError) as err:
        log.error("%s", err)
        return 2
    finally:
        for h in handlers:
            log.removeHandler(h)
            h.close()
    return status or 0


if __name__ == "__main__":
    sys.exit(main())
