"""Memory of a run: a scene whose memory would exceed what the process may use is refused
before it starts, where it runs (a cluster job checks against its own allocation on its
node, not against the machine that planned the workflow).

Units: bytes. The estimate counts the engine's per-particle arrays (positions, velocities and
the Gear-5 derivatives of translation and rotation: 17 arrays of 3 doubles; radius, mass and
their inverses; the neighbour list's reference positions), the Verlet list at about 12
partners a particle (an index and, with friction, a 3-vector of history each), the wall
history, and the contact records of one output (a copy of the state per sample in trajectory
mode is not included: that is bounded by its duration and interval).
"""

_BYTES_PER_PAIR_FRICTIONLESS = 8
_BYTES_PER_PAIR_FRICTIONAL = 8 + 24
_PAIRS_PER_PARTICLE = 12
_OVERHEAD = 1.5          # temporaries during list rebuilds and output


class ResourceError(ValueError):
    """A scene too large for this machine."""


def memory_estimate(n, frictional, n_walls=6):
    """Estimated peak memory (bytes) of a run with ``n`` particles."""
    per = 8 * (17 * 3 + 3 + 4)                                      # state arrays
    per += _PAIRS_PER_PARTICLE * (_BYTES_PER_PAIR_FRICTIONAL if frictional
                                  else _BYTES_PER_PAIR_FRICTIONLESS)
    per += 24 * n_walls if frictional else 0                        # wall history
    per += 8 * 13 * (_PAIRS_PER_PARTICLE // 2 + n_walls)            # contact records
    return int(_OVERHEAD * per * n)


def _meminfo_available():
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def _cgroup_limit():
    """The memory limit (bytes) of this process's control group (a container, a SLURM job
    confined by cgroups), from ``/proc/self/cgroup``; None when there is none."""
    try:
        with open("/proc/self/cgroup") as fh:
            lines = fh.read().splitlines()
    except OSError:
        return None
    for line in lines:
        _, controllers, path = line.split(":", 2)
        if controllers == "":                                    # cgroup v2
            files = [f"/sys/fs/cgroup{path}/memory.max", "/sys/fs/cgroup/memory.max"]
        elif "memory" in controllers.split(","):                 # cgroup v1
            files = [f"/sys/fs/cgroup/memory{path}/memory.limit_in_bytes",
                     "/sys/fs/cgroup/memory/memory.limit_in_bytes"]
        else:
            continue
        for f in files:
            try:
                with open(f) as fh:
                    text = fh.read().strip()
            except OSError:
                continue
            if text.isdigit() and int(text) < 2 ** 60:   # "max", or a huge number: no limit
                return int(text)
            break
    return None


_SLURM_UNITS = {"": 2 ** 20, "K": 2 ** 10, "M": 2 ** 20, "G": 2 ** 30, "T": 2 ** 40}


def _slurm_allocation(environ):
    """The memory (bytes) SLURM gave this job: ``SLURM_MEM_PER_NODE`` (MB), or
    ``SLURM_MEM_PER_CPU`` times its CPUs; in a job step that no longer has them (Snakemake's
    job steps drop them), the job's ``MinMemoryNode`` from ``scontrol``. None outside a
    SLURM job."""
    try:
        if environ.get("SLURM_MEM_PER_NODE"):
            return int(environ["SLURM_MEM_PER_NODE"]) * 2 ** 20
        if environ.get("SLURM_MEM_PER_CPU"):
            cpus = int(environ.get("SLURM_CPUS_PER_TASK") or environ.get("SLURM_CPUS_ON_NODE")
                       or 1)
            return int(environ["SLURM_MEM_PER_CPU"]) * cpus * 2 ** 20
    except ValueError:
        pass
    job = environ.get("SLURM_JOB_ID")
    if not job:
        return None
    import re
    import subprocess
    try:
        out = subprocess.run(["scontrol", "show", "job", "-o", job], capture_output=True,
                             text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    node = re.search(r"\bMinMemoryNode=(\d+)([KMGT]?)\b", out)
    if node:
        return int(node.group(1)) * _SLURM_UNITS[node.group(2)]
    cpu, cpus = (re.search(r"\bMinMemoryCPU=(\d+)([KMGT]?)\b", out),
                 re.search(r"\bNumCPUs=(\d+)", out))
    if cpu and cpus:
        return int(cpu.group(1)) * _SLURM_UNITS[cpu.group(2)] * int(cpus.group(1))
    return None


def available_memory(environ=None):
    """Memory (bytes) a new run in this process may use: the least of the machine's
    MemAvailable (/proc/meminfo), this process's control-group limit and, inside a SLURM
    job, its allocation; None when none of them is known."""
    import os
    known = [m for m in (_meminfo_available(), _cgroup_limit(),
                         _slurm_allocation(os.environ if environ is None else environ))
             if m is not None]
    return min(known) if known else None


def check_memory(scene):
    """Raise :class:`ResourceError` when the scene's estimate exceeds the memory this process
    may use (:func:`available_memory`). Returns the estimate (bytes)."""
    need = memory_estimate(scene.n_particles, scene.frictional, len(scene.box.walls) + 1)
    have = available_memory()
    if have is not None and need > have:
        raise ResourceError(
            f"scene key 'particles.count' = {scene.n_particles} is too large for this machine: "
            f"the run needs about {need / 2**30:.1f} GiB and {have / 2**30:.1f} GiB is "
            f"available to it (estimate {need / scene.n_particles:.0f} bytes a particle; "
            f"the least of the machine's available memory, its control group's limit and a "
            f"SLURM job's allocation)")
    return need
