"""Where a benchmark's JSON lines go: printed, and saved under ``benchmarks/results/`` in a file
named by the date, the commit and the CPU, so that the history of the measurements lives in
data and git rather than in prose.

    with Record("throughput") as rec:
        rec.line({"case": ..., "particle_steps_per_s": ...})

The file is ``benchmarks/results/<date>_<commit>_<cpu>_<benchmark>.jsonl`` (``_2``, ``_3``, ...
before ``.jsonl`` for further runs of the same day, commit and benchmark): its first line
describes the run (benchmark, date, commit with ``+dirty`` when the tree had changes, CPU,
cores, command line), then one line per result as printed. It is written when the run ends
(atomically: a temporary file renamed), so an interrupted run leaves no partial record.
"""

import json
import os
import platform
import re
import subprocess
import sys
import tempfile
from datetime import datetime, timezone

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")


def commit():
    """The checkout's short commit, with ``+dirty`` when tracked files have changes; 'nogit'
    outside a git checkout."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short=7", "HEAD"], cwd=HERE,
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=HERE, capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "nogit"
    return head + ("+dirty" if dirty else "")


def cpu():
    """The CPU's model name (``/proc/cpuinfo``), else the platform's processor string."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _slug(text):
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", text).strip("-")[:60]


class Record:
    """Collects a benchmark's result lines: :meth:`line` prints one (flushed) and keeps it;
    leaving the ``with`` block saves them all (also when the run failed part way: what was
    measured is kept, and the header says so)."""

    def __init__(self, benchmark, folder=RESULTS):
        self.benchmark = benchmark
        self.folder = folder
        self.lines = []
        now = datetime.now(timezone.utc)
        self.header = {"benchmark": benchmark, "date": now.isoformat(timespec="seconds"),
                       "commit": commit(), "cpu": cpu(), "cores": os.cpu_count(),
                       "python": platform.python_version(), "argv": sys.argv[1:]}
        self.path = os.path.join(folder, f"{now:%Y-%m-%d}_{_slug(self.header['commit'])}_"
                                         f"{_slug(self.header['cpu'])}_{benchmark}.jsonl")

    def line(self, result):
        print(json.dumps(result), flush=True)
        self.lines.append(result)

    def __enter__(self):
        return self

    def __exit__(self, kind, value, tb):
        if not self.lines:
            return False
        header = dict(self.header, complete=kind is None)
        os.makedirs(self.folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.folder, prefix=".", suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            for item in [header] + self.lines:
                fh.write(json.dumps(item) + "\n")
        stem, k = self.path[:-len(".jsonl")], 2
        while os.path.exists(self.path):      # a run of the same day and commit is kept
            self.path = f"{stem}_{k}.jsonl"
            k += 1
        os.replace(tmp, self.path)
        print(f"saved {os.path.relpath(self.path)}", file=sys.stderr)
        return False
