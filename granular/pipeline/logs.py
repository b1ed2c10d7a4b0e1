"""Where a job's messages go: the first line of every rule script, before its other imports,
so that an import that fails lands in the job's log and the log's first line says how long
the job took to start (benchmarks/README.md, "Start-up")."""

import logging
import os
import sys

log = logging.getLogger("granular")


def process_age():
    """Seconds since this process started, from Linux's ``/proc`` (10 ms resolution), or None
    where there is no ``/proc``."""
    try:
        with open("/proc/self/stat") as fh:  # field 22, after the command's "(...)"
            ticks = int(fh.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as fh:
            return float(fh.read().split()[0]) - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def log_to(path):
    """Send stderr (so tracebacks too) and the ``granular`` logger (progress lines included)
    to the log file ``path``; its first line gives the job's start-up, the seconds from the
    process's start to this call."""
    sys.stderr = open(path, "w", buffering=1)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s", "%H:%M:%S"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    age = process_age()
    if age is not None:
        log.info("started %.2f s after its process", age)
