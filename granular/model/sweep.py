"""Friction and particle-count sweeps: the cases of a sweep and the scene of each.

Units: SI. A sweep varies ``contact.friction`` and ``particles.count`` over a grid (and the
generator seed over a list). Particle count changes at fixed box and total mass: by default
the radii and the generation cell scale by ``(N_base/N)^(1/3)`` so the packing keeps its solid
volume and its generation column keeps its height; with ``keep_radii`` the radii (and cell)
stay and the column grows. The summary of a sweep's results is
:mod:`granular.analysis.sweeps`.
"""


def case_name(friction, count, seed):
    """Name of one sweep case, e.g. ``mu0.3_N4000_s1``."""
    return f"mu{friction:g}_N{count}_s{seed}"


def cases(sweep):
    """The cases of a sweep (a mapping with ``friction``, ``count``, ``seeds``): list of
    ``(name, friction, count, seed)``."""
    return [(case_name(mu, n, seed), float(mu), int(n), int(seed))
            for mu in sweep["friction"] for n in sweep["count"] for seed in sweep["seeds"]]


def case_scene(base, sweep, friction, count, seed, name):
    """The scene of one case: ``base`` (a Scene) updated with the sweep's ``scene``
    overrides, then friction, count and seed; radii and cell scaled unless ``keep_radii``."""
    scene = base.updated(sweep.get("scene") or {})
    m = scene.to_mapping()
    p = dict(m["particles"], count=int(count), seed=int(seed))
    if not sweep.get("keep_radii", False):
        scale = (scene.particles.count / count) ** (1.0 / 3.0)
        for key in ("radius_min", "radius_max", "cell_size"):
            p[key] = p[key] * scale
    return scene.updated({"name": name, "particles": p, "contact": {"friction": float(friction)}})
