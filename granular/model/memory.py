"""Memory of a run: a scene whose memory would exceed what the machine has is refused
before it starts.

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
