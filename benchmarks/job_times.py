"""Where a workflow's time goes, job by job: each rule's median seconds from Snakemake's own
benchmark files (``<results>/**/benchmarks/*.tsv``, column ``s``), for one or two runs.

    python benchmarks/job_times.py RESULTS [RESULTS_AFTER]
    python benchmarks/job_times.py --run OLD_TREE NEW_TREE [--configfile config/smoke.yaml ...]

With ``--run`` it first runs the workflow of each tree (a checkout's root; its package is
imported through ``PYTHONPATH``) into a fresh folder, old first, ``-c 2``, timing each run's
wall clock, so both are measured on the same machine in the same session. Figures are one
rule (``figure``); the studies' benchmark files are named by their study. Each run is a
session of its own whose autogroup gets nice -20 (as root; else it runs as it is), so that
other work on the machine takes little from it: Linux shares the CPU between autogroups, and
a plain ``nice`` of other work does not cross them. Prints (and saves,
``record.py``) one line per rule, ``{"rule", "jobs", "median_s", "total_s",
"startup_median_s"}`` for each run (``startup_median_s``: the median of the seconds from a
job's process start to its log's first line, ``granular.pipeline.logs``; None for logs
without it), and with two runs ``"after_over_before"``; then a ``"summary"`` line with the
job-seconds and, with ``--run``, the wall times and each Snakemake process's own CPU seconds
(user and system, its children not counted).
"""

import argparse
import collections
import contextlib
import csv
import glob
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from record import Record  # noqa: E402

STARTED = re.compile(r"started ([0-9.]+) s after its process")


def rule_seconds(results, exclude=("smoke",)):
    """``({rule: [seconds of each job]}, {rule: [start-up seconds of each job]})`` from the
    benchmark files under ``results`` and the logs beside them, but for the top folders
    ``exclude`` (the smoke run's, ``results/smoke``, inside the default's)."""
    found, startups = collections.defaultdict(list), collections.defaultdict(list)
    for path in glob.glob(os.path.join(results, "**", "benchmarks", "*.tsv"), recursive=True):
        rule = os.path.splitext(os.path.basename(path))[0]
        if os.sep + "figures" in path or rule.startswith("fig"):
            rule = "figure"
        if os.path.relpath(path, results).split(os.sep)[0] in exclude:
            continue
        with open(path, newline="") as fh:
            found[rule] += [float(row["s"]) for row in csv.DictReader(fh, delimiter="\t")]
        log = path.replace(os.sep + "benchmarks" + os.sep, os.sep + "logs" + os.sep)[:-4] + ".log"
        with contextlib.suppress(OSError), open(log) as fh:
            started = STARTED.search(fh.readline())
            if started:
                startups[rule].append(float(started.group(1)))
    return found, startups


def _own_cpu(pid):
    """User and system CPU seconds of process ``pid`` itself (``/proc/<pid>/stat``)."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    tick = os.sysconf("SC_CLK_TCK")
    return int(fields[11]) / tick, int(fields[12]) / tick


def run_workflow(tree, results, configfiles):
    """``(wall seconds, (user, system) CPU seconds of the Snakemake process)`` of
    ``snakemake -c 2`` of ``tree`` writing into ``results``."""
    env = dict(os.environ, PYTHONPATH=os.path.abspath(tree))
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "snakemake", "-c", "2", "--configfile",
                             *configfiles, "--config", f"results={results}", "--quiet"],
                            cwd=tree, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    with contextlib.suppress(OSError):
        with open(f"/proc/{proc.pid}/autogroup", "w") as fh:
            fh.write("-20")
    cpu = (0.0, 0.0)
    while proc.poll() is None:
        with contextlib.suppress(OSError, IndexError):
            cpu = _own_cpu(proc.pid)
        time.sleep(1.0)
    wall = time.perf_counter() - t0
    if proc.returncode:
        raise SystemExit(f"snakemake of {tree} failed with exit status {proc.returncode}")
    return wall, cpu


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", help="results folders, or with --run two trees")
    ap.add_argument("--run", action="store_true", help="run the workflow of each tree first")
    ap.add_argument("--keep", metavar="DIR", help="with --run: write the runs' results into "
                    "DIR/run0 and DIR/run1 and keep them (for tools/compare_results.py)")
    ap.add_argument("--configfile", nargs="+", default=["config/smoke.yaml"],
                    help="config files of each run, relative to the tree, later ones "
                         "updating earlier ones")
    args = ap.parse_args()
    if len(args.folders) > 2:
        ap.error("one or two folders")
    walls, cpus = [], []
    with tempfile.TemporaryDirectory() as tmp:
        folders = args.folders
        if args.run:
            folders = []
            for k, tree in enumerate(args.folders):
                out = os.path.join(os.path.abspath(args.keep or tmp), f"run{k}")
                wall, cpu = run_workflow(tree, out, args.configfile)  # relative: to the tree
                walls.append(wall)
                cpus.append(cpu)
                folders.append(out)
        runs, startups = zip(*(rule_seconds(f) for f in folders))
    with Record("job_times") as rec:
        for rule in sorted(set().union(*runs)):
            line = {"rule": rule}
            for k, r in enumerate(runs):
                tag = "" if len(runs) == 1 else ("_before", "_after")[k]
                s = r.get(rule, [])
                up = startups[k].get(rule, [])
                line.update({f"jobs{tag}": len(s),
                             f"median_s{tag}": round(statistics.median(s), 2) if s else None,
                             f"total_s{tag}": round(sum(s), 1),
                             f"startup_median_s{tag}": round(statistics.median(up), 2)
                             if up else None})
            if len(runs) == 2 and line["median_s_before"] and line["median_s_after"]:
                line["after_over_before"] = round(line["median_s_after"]
                                                  / line["median_s_before"], 2)
            rec.line(line)
        summary = {"summary": True, "folders": args.folders,
                   "job_seconds": [round(sum(map(sum, r.values())), 1) for r in runs]}
        if walls:
            summary.update(configfile=args.configfile, wall_s=[round(w, 1) for w in walls],
                           snakemake_cpu_s=[[round(c, 1) for c in cpu] for cpu in cpus])
        rec.line(summary)


if __name__ == "__main__":
    main()
