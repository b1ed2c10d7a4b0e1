"""Where a job's messages go: the first line of every rule script."""

import logging
import sys


def log_to(path):
    """Send stderr (so tracebacks too) and the ``granular`` logger (progress lines included)
    to the log file ``path``."""
    sys.stderr = open(path, "w", buffering=1)
    log = logging.getLogger("granular")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s", "%H:%M:%S"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)
