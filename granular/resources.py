"""Resource estimates: a scene whose memory would exceed what the machine has is refused
before it starts.

Units: bytes. The estimate counts the engine's per-particle arrays (positions, velocities and
the Gear-5 derivatives of translation and rotation: 17 arrays of 3 doubles; radius, mass and
their inverses; the neighbour list's reference positions), the Verlet list at about 12
partners a particle (an index and, with friction, a 3-vector of history each), the wall
history, and the contact records of one output (a copy of the state per sample in trajectory
mode is not included: that is bounded by its duration and interval).
"""

import os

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


def available_memory():
    """Memory available to a new run (bytes): MemAvailable of /proc/meminfo, else None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def check_memory(scene):
    """Raise :class:`ResourceError` when the scene's estimate exceeds the available memory."""
    need = memory_estimate(scene.n_particles, scene.frictional, len(scene.box.walls) + 1)
    have = available_memory()
    if have is not None and need > have:
        raise ResourceError(
            f"scene key 'particles.count' = {scene.n_particles} is too large for this machine: "
            f"the run needs about {need / 2**30:.1f} GiB and {have / 2**30:.1f} GiB is "
            f"available (estimate {need / scene.n_particles:.0f} bytes a particle)")
    return need


# --------------------------------------------------------------------------- cluster jobs
# What a workflow job asks a cluster scheduler for (workflow/profiles/slurm): threads, memory
# (MB) and wall time (minutes), from the scene alone, before anything runs.

THROUGHPUT = {True: 5.0e6, False: 1.3e7}
"""Particle-steps per second and core of the Gear-5 kernels, frictional (True) and
frictionless (False): benchmarks/throughput.py gives 5.7 M and 13.9 M on the paper scene
(README, "Physics"), rounded down."""
BASELINE_MB = 400          # Python, numpy, xarray and the numba kernels of a job
RUNTIME_SAFETY = 2.0       # slower nodes, denser packings, list rebuilds, output
STARTUP_S = 120.0          # interpreter start, imports, numba compilation on a cold cache
RUNTIME_FLOOR_MIN = 10     # no job asks for less (queues start short jobs as soon)
ANALYSIS_S_PER_PARTICLE = 2.0e-3  # spheres/field/figures: 1.5 s at N = 1980, with margin
SIMULATED_STAGES = ("generate", "settle", "compact")


def _representative_particles(scene):
    """The particles that set the time step of a scene: an explicit scene's own; for a
    generated one, its smallest (so stiffest) particle at the bottom and the top of the
    generation column at the largest initial speed, with the density that ``total_mass``
    gives to radii uniform in their range. Nothing is drawn or allocated, so a scene of any
    size costs nothing to plan."""
    import numpy as np
    p = scene.particles
    rho = scene.material.density
    if p.explicit is not None:
        e = p.explicit
        radius = np.asarray(e.radius, dtype=float)
        return (np.asarray(e.position, dtype=float), np.asarray(e.velocity, dtype=float),
                radius, rho * 4.0 / 3.0 * np.pi * radius ** 3)
    r0, r1 = p.radius_min, p.radius_max
    mean_r3 = r0 ** 3 if r1 <= r0 else (r1 ** 4 - r0 ** 4) / (4.0 * (r1 - r0))
    if p.total_mass is not None:
        rho = p.total_mass / (p.count * 4.0 / 3.0 * np.pi * mean_r3)
    lower, upper = scene.box.lower, scene.box.upper
    c = p.cell_size
    nx = max(int(np.floor((upper[0] - lower[0]) / c + 1e-9)), 1)
    ny = max(int(np.floor((upper[1] - lower[1]) / c + 1e-9)), 1)
    layers = -(-p.count // (nx * ny))
    z0 = lower[2] if lower[2] is not None else 0.0
    position = np.array([[0.0, 0.0, z0 + 0.5 * c], [0.0, 0.0, z0 + (layers - 0.5) * c]])
    velocity = np.array([[p.max_speed, 0.0, 0.0], [0.0, 0.0, 0.0]])
    radius = np.array([r0, r1])
    return position, velocity, radius, rho * 4.0 / 3.0 * np.pi * radius ** 3


def time_step_estimate(scene):
    """The time step (s) a scene's run will take: its explicit ``dt``, or the ``auto`` one of
    :func:`granular.timestep.choose_dt` on :func:`_representative_particles` (the engine's
    to within about 1 %)."""
    from .timestep import choose_dt
    if scene.integrator.dt != "auto":
        return float(scene.integrator.dt)
    return choose_dt(scene, *_representative_particles(scene))[0]


def simulated_time(scene, stage):
    """Seconds of simulated time a stage may run: ``settle.max_time`` (an upper bound: it
    stops once settled), ``compact.duration``; 0 for generate."""
    return {"generate": 0.0, "settle": scene.settle.max_time,
            "compact": scene.compact.duration}.get(stage, 0.0)


def job_resources(scene, stage, attempt=1):
    """What a workflow job of ``stage`` on ``scene`` asks a cluster for:
    ``{"threads", "mem_mb", "runtime"}`` (threads, MB, minutes).

    - threads: 1, the serial kernels (whose runs are bit for bit a local run's, on CPUs with
      FMA: :data:`granular.contact.FMA`). A job given more (``--set-threads settle=8``)
      keeps the one-core runtime: an over-estimate.
    - mem_mb: :func:`memory_estimate` of the scene plus :data:`BASELINE_MB`, twice the
      estimate for the analysis and figure stages (they hold the state and its contacts
      as datasets), rounded up to 100 MB; 1.5 times more for each retry (a job killed for
      memory gets more).
    - runtime: steps (simulated time / :func:`time_step_estimate`) times particles over
      :data:`THROUGHPUT`, times :data:`RUNTIME_SAFETY`, plus :data:`STARTUP_S`; analysis
      stages :data:`ANALYSIS_S_PER_PARTICLE` a particle; at least
      :data:`RUNTIME_FLOOR_MIN`; ``attempt`` times that on a retry (a job killed at its
      time limit resumes from its checkpoint and gets longer to finish).
    """
    from math import ceil
    n = scene.n_particles
    frictional = bool(scene.frictional)
    need = memory_estimate(n, frictional, len(scene.box.walls) + 1)
    if stage in SIMULATED_STAGES:
        steps = simulated_time(scene, stage) / time_step_estimate(scene)
        seconds = STARTUP_S + RUNTIME_SAFETY * steps * n / THROUGHPUT[frictional]
    else:
        need *= 2
        seconds = STARTUP_S + ANALYSIS_S_PER_PARTICLE * n
    attempt = max(int(attempt), 1)
    mem_mb = (BASELINE_MB + need / 2 ** 20) * 1.5 ** (attempt - 1)
    runtime = max(RUNTIME_FLOOR_MIN, ceil(seconds / 60.0))
    return {"threads": 1, "mem_mb": ceil(mem_mb / 100.0) * 100,
            "runtime": runtime * attempt}
