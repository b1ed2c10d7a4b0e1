"""Small scenes shared by the tests."""

import copy

_TINY = {
    "particles": {"count": 12, "radius_min": 0.030, "radius_max": 0.035, "total_mass": None},
    "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.2, 0.2, None],
            "walls": ["x_min", "x_max", "y_min", "y_max", "z_min"]},
    "settle": {"kinetic_energy_threshold": 1.0e-5, "window": 0.2, "max_time": 5.0,
               "snapshot_times": [0.2]},
    "compact": {"duration": 0.05, "sample_interval": 0.01},
}


def tiny(name="tiny", friction=0.3, snapshot_times=(0.2,)):
    """12 particles in 3 layers of 2 x 2 cells (0.2 x 0.2 m box): generate, settle (about 2 s
    of simulated time) and compact run in about a second."""
    m = copy.deepcopy(_TINY)
    m["name"] = name
    m["contact"] = {"friction": friction}
    m["settle"]["snapshot_times"] = list(snapshot_times)
    return m
