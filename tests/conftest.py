"""Shared fixtures: hand-made scenes of explicit spheres, a sampler for engine runs and the
'granular' logger restored after a test. The tests mirror the package (tests/engine/ for
granular/engine/, ...); the small scenes they share are ``scenes.py`` here."""

import logging
import sys
from pathlib import Path

import numpy as np
import pytest

from granular.engine.engine import Engine
from granular.model import generate
from granular.model.scene import Scene

sys.path.insert(0, str(Path(__file__).resolve().parent))     # `import scenes` from every folder


@pytest.fixture
def restore_logger():
    """The 'granular' logger's handlers and level as they were before the test: the handlers
    added meanwhile (``cli.main`` adds a file and a terminal handler) removed and closed."""
    log = logging.getLogger("granular")
    handlers, level = list(log.handlers), log.level
    yield
    for h in list(log.handlers):
        if h not in handlers:
            log.removeHandler(h)
            h.close()
    log.setLevel(level)


@pytest.fixture
def explicit_scene():
    """Factory of validated scenes of explicit spheres: ``make(position, radius, velocity=None,
    angular_velocity=None, overlap_tolerance=None, **sections)``. Unless a section says
    otherwise the scene has no walls and no gravity; other sections take the schema defaults."""

    def make(position, radius, velocity=None, angular_velocity=None, overlap_tolerance=None,
             **sections):
        explicit = {"position": np.asarray(position, dtype=float).tolist(),
                    "radius": radius if np.isscalar(radius) else list(map(float, radius))}
        for key, value in (("velocity", velocity), ("angular_velocity", angular_velocity)):
            if value is not None:
                explicit[key] = np.asarray(value, dtype=float).tolist()
        if overlap_tolerance is not None:
            explicit["overlap_tolerance"] = overlap_tolerance
        mapping = {"box": {"walls": []}, "gravity": [0.0, 0.0, 0.0]}
        mapping.update(sections)
        mapping["particles"] = {"explicit": explicit}
        return Scene.from_mapping(mapping)

    return make


@pytest.fixture
def sample_run():
    """Runner: ``sample_run(scene, duration, every=None, dt=None, probe=...)`` builds an
    Engine (``dt`` forced when given), calls ``probe(engine)`` at t = 0 and then every
    ``every`` seconds (default: every step) and returns ``(engine, list of probe results)``."""

    def run(scene, duration, every=None, dt=None, probe=None):
        probe = probe or (lambda e: None)
        eng = Engine(scene, generate.particles(scene), dt=dt)
        out = [probe(eng)]
        eng.run(duration, eng.dt if every is None else every, lambda e: out.append(probe(e)))
        return eng, out

    return run
