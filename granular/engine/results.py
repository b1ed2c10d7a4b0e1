"""What the two stages return in memory, whichever engine ran them (this project's,
:mod:`granular.engine.runs`, or LAMMPS, :mod:`granular.lammps.runs`): the settled state with
its energy history and snapshots, and the compaction's sampled series. Numba-free, so that
the readers of other codes' runs need no kernels.

Units: SI (s, m, kg, N, J, Pa).
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class SettleResult:
    state: dict                 # the settled state (full_state)
    time: np.ndarray            # sample times (s)
    kinetic_energy: np.ndarray  # J at each sample, translation and rotation
    translational_energy: np.ndarray  # J at each sample, translation only
    snapshots: dict             # requested time -> (actual time, positions (N,3))
    dt: float
    end: tuple = None           # (engine snapshot, series) to continue from, when asked


@dataclass
class CompactResult:
    state: dict               # final state (full_state)
    time: np.ndarray          # sample times (s)
    wall_force: np.ndarray    # (time, 6, 3) force of the particles on each wall (N)
    wall_position: np.ndarray  # (time, 6) coordinate of each wall along its axis (m), NaN if absent
    box_lower: np.ndarray     # (time, 3) box bounds (m), see analysis.stress.box_bounds
    box_upper: np.ndarray
    stress_eq1: np.ndarray    # (time, 3, 3) Eq. 1 over the current box (Pa)
    kinetic_energy: np.ndarray
    weight: float             # N: total mass times |g|
    dt: float


def not_settled(s, judged):
    """The message of a settle that reached ``settle.max_time`` unsettled (``s`` the scene's
    settle section, ``judged`` the energies it judged, J)."""
    return (f"settling did not finish: after settle.max_time = {s.max_time:g} s the {s.energy} "
            f"kinetic energy over the last settle.window = {s.window:g} s peaks at "
            f"{max(judged[-s.window_samples - 1:]):.4g} J, above "
            f"settle.kinetic_energy_threshold = {s.kinetic_energy_threshold:g} J. Raise max_time "
            "or the threshold"
            + (" (or judge the translational energy, settle.energy: a caged particle spinning "
               "about its contact normals keeps its rotational energy)"
               if s.energy == "total" else "") + ".")
