"""The paper scene's settled state, the starting point of every benchmark.

``settled_state(mu, folder)`` reads ``<folder>/paper_mu{mu}/settled.nc`` when the workflow has
made it, else settles the paper scene here (about a minute). No side effects on import (the
benchmarks choose their own thread settings before they load granular's kernels).
"""

import os


def settled_state(mu, folder):
    """The settled paper scene with friction ``mu`` as a state dict, contacts included."""
    from granular.engine import runs
    from granular.io import datasets
    from granular.model.scene import Scene
    path = os.path.join(folder, f"paper_mu{mu:g}", "settled.nc")
    if os.path.exists(path):
        return datasets.state_from_dataset(datasets.open_dataset(path, "settle"))
    return runs.settle(Scene.from_mapping({"contact": {"friction": mu}})).state
