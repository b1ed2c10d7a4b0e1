"""What a workflow job asks a cluster scheduler for (workflow/profiles/slurm): threads, memory
(MB) and wall time (minutes), from the scene alone, before anything runs."""

from dataclasses import replace
from functools import lru_cache
from math import ceil

import numpy as np

from ..model.generate import explicit_particles, sphere_volume
from ..model.memory import memory_estimate
from ..model.timestep import choose_dt
from .registry import SIMULATION_CHAIN, STAGES

THROUGHPUT = {True: 5.0e6, False: 1.3e7}
"""Particle-steps per second and core of the Gear-5 kernels, frictional (True) and
frictionless (False): below what benchmarks/throughput.py gives on the paper scene
(benchmarks/README.md)."""
BASELINE_MB = 400          # Python, numpy, xarray and the numba kernels of a job
RUNTIME_SAFETY = 2.0       # slower nodes, denser packings, list rebuilds, output
STARTUP_S = 120.0          # interpreter start, imports, numba compilation on a cold cache
RUNTIME_FLOOR_MIN = 10     # no job asks for less (queues start short jobs as soon)
ANALYSIS_S_PER_PARTICLE = 2.0e-3  # spheres, field, figures (s a particle), with a margin
PARTICLES_PER_THREAD = 4000
"""A long simulating job asks for one thread per this many particles: where a second thread
pays (measured: benchmarks/README.md, "Current figures", the scaling table)."""
MAX_JOB_THREADS = 8        # a cap: more than two threads is not measured here
PARALLEL_MIN_SECONDS = 60.0
"""A job whose kernels take less than this on one core (steps x particles / throughput,
without the safety factor) stays serial, bit for bit a local serial run."""


def _representative_particles(scene):
    """The particles that set the time step of a scene: an explicit scene's own; for a
    generated one, its smallest (so stiffest) particle at the bottom and the top of the
    generation column at the largest initial speed, with the density that ``total_mass``
    gives to radii uniform in their range. Nothing is drawn or allocated, so a scene of any
    size costs nothing to plan."""
    p = scene.particles
    if p.explicit is not None:
        e = explicit_particles(scene)
        return e["position"], e["velocity"], e["radius"], e["mass"]
    rho = scene.material.density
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
    return position, velocity, radius, rho * sphere_volume(radius)


def time_step_estimate(scene):
    """The time step (s) a scene's run will take: its explicit ``dt``, or the ``auto`` one of
    :func:`granular.model.timestep.choose_dt` on :func:`_representative_particles` (the engine's
    to within about 1 %). Neither depends on a generated scene's name or seed, so an
    ensemble's members share one estimate: a plan asks it of each member for the threads,
    resources and priority of each of its jobs."""
    if scene.integrator.dt != "auto":
        return float(scene.integrator.dt)
    if scene.particles.explicit is None:
        scene = replace(scene, name="", particles=replace(scene.particles, seed=0))
    return _auto_dt(scene)


@lru_cache(maxsize=4096)
def _auto_dt(scene):
    return choose_dt(scene, *_representative_particles(scene))[0]


def simulated_time(scene, stage):
    """Seconds of simulated time a stage may run: ``settle.max_time`` (an upper bound: it
    stops once settled), ``compact.duration``; 0 for generate."""
    return {"generate": 0.0, "settle": scene.settle.max_time,
            "compact": scene.compact.duration}.get(stage, 0.0)


def job_threads(n_particles, core_seconds):
    """Threads a simulating job asks for: 1 when its kernels take less than
    :data:`PARALLEL_MIN_SECONDS` on one core (``core_seconds``), else one per
    :data:`PARTICLES_PER_THREAD` particles, between 1 and :data:`MAX_JOB_THREADS`."""
    if core_seconds < PARALLEL_MIN_SECONDS:
        return 1
    return max(1, min(MAX_JOB_THREADS, n_particles // PARTICLES_PER_THREAD))


LAMMPS_SLOWER = 4.0
"""How much more a core of LAMMPS takes than :data:`THROUGHPUT` for the same steps, with its
binned wall fixes and the dumps the reader takes (benchmarks/README.md, "LAMMPS")."""


def kernel_seconds(scene, stage):
    """One-core kernel time (s) a simulating stage may take: steps (simulated time /
    :func:`time_step_estimate`) times particles over :data:`THROUGHPUT` (and
    :data:`LAMMPS_SLOWER` times that on LAMMPS)."""
    steps = simulated_time(scene, stage) / time_step_estimate(scene)
    slower = LAMMPS_SLOWER if scene.engine.name == "lammps" else 1.0
    return slower * steps * scene.n_particles / THROUGHPUT[bool(scene.frictional)]


def job_priority(scene, stage):
    """Snakemake's ``priority:`` of a job of a simulating ``stage``: the one-core kernel
    seconds of it and of the stages after it on its scene (:func:`kernel_seconds`), so that
    of the jobs ready the start of the longest chain runs first (the large settles overlap
    the short jobs instead of running last, one after another). Whole seconds."""
    rest = SIMULATION_CHAIN[SIMULATION_CHAIN.index(stage):]
    return int(round(sum(kernel_seconds(scene, s) for s in rest)))


def job_resources(scene, stage, attempt=1):
    """What a workflow job of ``stage`` on ``scene`` asks a cluster for:
    ``{"threads", "mem_mb", "runtime"}`` (threads, MB, minutes), by the stage's ``resources``
    rule (:mod:`granular.pipeline.registry`: ``simulation`` or ``analysis``).

    - threads: :func:`job_threads` of the scene's particles and its one-core kernel time: 1,
      the serial kernels (bit for bit a local serial run's, on CPUs with FMA:
      :data:`granular.engine.contact.FMA`), for all but long runs of large scenes, which get
      the parallel kernels (the same result up to the order of summation; the datasets
      record ``kernel_threads``). These are the kernels' blocks; the cores a job runs them
      on (:func:`local_threads`; Snakemake gives a job at most ``--cores``, and
      ``--set-threads settle=8`` overrides) do not change its dataset. A lammps scene's
      ``engine.ranks`` are its threads (one core a rank; without ranks the job's threads
      become its ranks). The runtime stays the one-core estimate: an over-estimate on more
      threads.
    - tasks, cpus_per_task: a lammps job of more than one rank is an MPI job of that many
      tasks of one CPU each (the SLURM executor's ``--ntasks``); None (no such resource)
      for every other job.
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
    n = scene.n_particles
    frictional = bool(scene.frictional)
    need = memory_estimate(n, frictional, len(scene.box.walls) + 1)
    threads = 1
    if STAGES[stage].resources == "simulation":
        core_seconds = kernel_seconds(scene, stage)
        threads = job_threads(n, core_seconds)
        if scene.engine.name == "lammps" and scene.engine.ranks:
            threads = scene.engine.ranks        # one core a rank
        seconds = STARTUP_S + RUNTIME_SAFETY * core_seconds
    else:
        need *= 2
        seconds = STARTUP_S + ANALYSIS_S_PER_PARTICLE * n
    attempt = max(int(attempt), 1)
    mem_mb = (BASELINE_MB + need / 2 ** 20) * 1.5 ** (attempt - 1)
    runtime = max(RUNTIME_FLOOR_MIN, ceil(seconds / 60.0))
    out = {"threads": threads, "mem_mb": ceil(mem_mb / 100.0) * 100,
           "runtime": runtime * attempt, "tasks": None, "cpus_per_task": None}
    if STAGES[stage].resources == "simulation" and scene.engine.name == "lammps" \
            and threads > 1:
        out.update(tasks=threads, cpus_per_task=1)   # an MPI job: a task a rank
    return out


def local_threads(scene, stage, cores):
    """`threads:` of a job in a local run of ``cores`` cores (None: a cluster's job, which
    asks for :func:`job_resources`' threads): those threads, but at most half the cores
    (at least one), since Snakemake starts a job only when all its threads are free at once
    and with one-thread jobs ready that is rarely so. This engine's kernels still cut the
    work into the plan's blocks and queue the blocks beyond the threads
    (:func:`granular.pipeline.simulation.set_job_threads`), so the dataset is the same on
    any number of cores. A LAMMPS job keeps its threads: they are its MPI ranks, which
    change its sums."""
    threads = job_resources(scene, stage)["threads"]
    if cores is None or scene.engine.name == "lammps":
        return threads
    return max(1, min(threads, int(cores) // 2))
