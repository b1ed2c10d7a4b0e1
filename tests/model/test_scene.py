"""Tests for granular.model.scene: defaults, round trips, refusals with clear messages."""

import copy
import json
import math
import re
import time
from importlib import resources

import jsonschema
import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from granular.model.scene import WALL_LABELS, Box, Scene, SceneError

PAPER = {
    "name": "scene",
    "particles": {"count": 1980, "radius_min": 0.030, "radius_max": 0.035, "total_mass": 143.7,
                  "cell_size": 0.1, "max_speed": 0.3, "seed": 1, "explicit": None},
    "material": {"density": 500.0, "youngs_modulus": 0.3e6, "poisson_ratio": 0.30,
                 "shear_modulus": 0.11e6},
    "contact": {"alpha": 1.0, "friction": 0.0, "damping_normal": 60.0, "damping_tangential": 10.0,
                # this project's tangential law (left out of the stages' parameters)
                "tangential": {"cap": "total", "dashpot_in_cap": True,
                               "history": "rotate_keep_length", "rescale": "spring",
                               "stiffness": "mindlin", "stiffness_ratio": None}},
    "box": {"lower": [0.0, 0.0, 0.0], "upper": [0.7, 0.6, None],
            "walls": ["x_min", "x_max", "y_min", "y_max", "z_min"]},
    "wall_material": {"youngs_modulus": None, "poisson_ratio": None, "shear_modulus": None,
                      "friction": None, "damping_normal": None, "damping_tangential": None,
                      "rigid": False, "per_wall": {lb: None for lb in WALL_LABELS}},
    "gravity": [0.0, 0.0, -9.81],
    "integrator": {"scheme": "gear5", "dt": "auto", "dt_fraction": None,
                   "max_impact_velocity": None, "skin": None},
    "settle": {"kinetic_energy_threshold": 1.0e-3, "energy": "total", "window": 0.5,
               "max_time": 30.0, "sample_interval": 0.01, "snapshot_times": [1.0]},
    "compact": {"wall": "z_max", "velocity": -0.01, "duration": 1.0, "sample_interval": 0.01},
    "guard": {"max_overlap_fraction": 1.5, "max_energy_jump": 0.1},
    "checkpoint": {"interval": 1.0},
    "engine": {"name": "granular", "ranks": None, "stiffness_tolerance": 1.0e-3,
               "wall_stiffness_tolerance": 1.0e-2},
}

R = 0.05
TWO_SPHERES = {  # touching exactly, 0.1 m apart, both resting on the floor
    "name": "two_spheres",
    "particles": {"explicit": {"position": [[0.1, 0.1, R], [0.2, 0.1, R]], "radius": R,
                               "velocity": [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]}},
    "box": {"walls": []},
}


def explicit(position, radius=R, walls=("z_min",), **extra):
    return {"particles": {"explicit": {"position": position, "radius": radius, **extra}},
            "box": {"walls": list(walls)}}


def refusal(mapping):
    with pytest.raises(SceneError) as info:
        Scene.from_mapping(mapping)
    return str(info.value)


# ------------------------------------------------------------------- defaults


def test_defaults_are_the_paper_scene():
    scene = Scene.from_mapping({})
    assert scene.to_mapping() == PAPER
    assert scene.material.youngs_modulus == 3.0e5 and scene.contact.alpha == 1.0
    assert scene.gravity == (0.0, 0.0, -9.81) and isinstance(scene.gravity, tuple)
    assert scene.box.lower == (0.0, 0.0, 0.0) and scene.box.upper == (0.7, 0.6, None)
    assert scene.n_particles == 1980 and not scene.frictional
    assert scene.particles.explicit is None and scene.integrator.dt == "auto"


def test_auto_fraction_follows_the_scheme_unless_given():
    """dt_fraction null takes the scheme's default, also after the scheme is changed by an
    update (the default is not frozen into the scene); a given value is kept."""
    gear = Scene.from_mapping({})
    assert gear.integrator.dt_fraction is None
    verlet = gear.updated({"integrator": {"scheme": "verlet"}})
    assert (gear.integrator.auto_fraction, verlet.integrator.auto_fraction) == (0.04, 0.01)
    assert verlet.updated({"integrator": {"dt_fraction": 0.02}}).integrator.auto_fraction == 0.02


def test_partial_section_keeps_other_defaults_and_input_is_not_modified():
    given_mapping = {"material": {"density": 400}}
    scene = Scene.from_mapping(given_mapping)
    assert given_mapping == {"material": {"density": 400}}
    assert scene.material.density == 400.0 and isinstance(scene.material.density, float)
    assert scene.material.poisson_ratio == 0.3 and scene.contact.damping_normal == 60.0


def test_box_bound_and_wall_labels():
    box = Scene.from_mapping({}).box
    assert WALL_LABELS == ("x_min", "x_max", "y_min", "y_max", "z_min", "z_max")
    assert [box.bound(w) for w in WALL_LABELS] == [0.0, 0.7, 0.0, 0.6, 0.0, None]
    with pytest.raises(ValueError):
        box.bound("top")
    assert isinstance(box, Box)


def test_frictional_and_n_particles():
    assert Scene.from_mapping({"contact": {"friction": 0.3}}).frictional
    assert Scene.from_mapping({"particles": {"count": 7}}).n_particles == 7
    assert Scene.from_mapping(TWO_SPHERES).n_particles == 2


# ----------------------------------------------------------------- round trips


@pytest.mark.parametrize("mapping", [{}, TWO_SPHERES,
                                     {"integrator": {"dt": 1e-5, "scheme": "verlet", "skin": 0.002},
                                      "particles": {"total_mass": None}}])
def test_to_mapping_round_trip(mapping):
    scene = Scene.from_mapping(mapping)
    out = scene.to_mapping()
    assert json.loads(json.dumps(out)) == out  # plain JSON types only
    again = Scene.from_mapping(out)
    assert again == scene and again.to_mapping() == out


def test_yaml_round_trip(tmp_path):
    scene = Scene.from_mapping(TWO_SPHERES).updated({"contact": {"alpha": 1.5, "friction": 0.3}})
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(scene.to_mapping()))
    assert Scene.from_yaml(path).to_mapping() == scene.to_mapping()


def test_yaml_hand_written(tmp_path):
    path = tmp_path / "paper.yaml"
    path.write_text("name: paper   # comment\nmaterial:\n  youngs_modulus: 0.3e6\n"
                    "  shear_modulus: 11e4\ncontact: {friction: 0.3}\nbox:\n  walls: []\n")
    scene = Scene.from_yaml(path)
    assert scene.name == "paper" and scene.frictional and scene.box.walls == ()
    assert scene.material.youngs_modulus == 3.0e5 and scene.material.shear_modulus == 1.1e5
    (tmp_path / "empty.yaml").write_text("")
    assert Scene.from_yaml(tmp_path / "empty.yaml") == Scene.from_mapping({})


@pytest.mark.parametrize("text, fragment", [
    ("material:\n  density: 1\n  density: 2\n", "duplicate key 'density'"),
    ("material: [1, 2\n", "not valid YAML"),
    ("- 1\n- 2\n", "must be a mapping"),
])
def test_yaml_refusals(tmp_path, text, fragment):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(SceneError, match=re.escape(fragment)):
        Scene.from_yaml(path)


def test_updated_deep_merges_and_revalidates():
    scene = Scene.from_mapping({})
    rough = scene.updated({"contact": {"friction": 0.3}, "box": {"upper": [0.7, 0.6, 2.0]}})
    assert rough.contact.friction == 0.3 and rough.contact.damping_normal == 60.0
    assert rough.box.upper == (0.7, 0.6, 2.0) and rough.box.walls == scene.box.walls
    assert scene.contact.friction == 0.0  # the original is untouched
    with pytest.raises(SceneError, match="contact.friction"):
        scene.updated({"contact": {"friction": -1}})
    one = Scene.from_mapping(TWO_SPHERES).updated(
        {"particles": {"explicit": {"position": [[0.5, 0.5, 0.5]], "radius": 0.01}}})
    assert one.n_particles == 1 and one.particles.explicit.velocity.tolist() == [[0.0, 0.0, 0.0]]


# ---------------------------------------------------------------- refusals


BAD = [  # (overrides, key named in the message, value as shown, fragment of the rule)
    ({"particles": {"radius_min": -0.01}}, "particles.radius_min", "-0.01", "> 0"),
    ({"particles": {"radius_max": 0.02}}, "particles.radius_max", "0.02",
     "particles.radius_min = 0.03"),
    ({"material": {"poisson_ratio": 0.5}}, "material.poisson_ratio", "0.5", "(-1, 0.5)"),
    ({"material": {"poisson_ratio": -1}}, "material.poisson_ratio", "-1", "(-1, 0.5)"),
    ({"material": {"youngs_modulus": 0}}, "material.youngs_modulus", "0", "> 0"),
    ({"contact": {"alpha": 2}}, "contact.alpha", "2", "1 (Hooke) or 1.5 (Hertz)"),
    ({"contact": {"alpha": True}}, "contact.alpha", "True", "1.5"),
    ({"material": {"youngs_modulu": 3e5}}, "material.youngs_modulu", "300000.0",
     "did you mean 'youngs_modulus'"),
    ({"materials": {}}, "materials", "{}", "unknown key"),
    ({"material": {"density": "heavy"}}, "material.density", "'heavy'", "number > 0"),
    ({"material": 5}, "material", "5", "mapping"),
    ({"material": {"density": math.nan}}, "material.density", "nan", "finite"),
    ({"contact": {"friction": math.inf}}, "contact.friction", "inf", "finite"),
    ({"gravity": [0.0, 0.0, -math.inf]}, "gravity[2]", "-inf", "finite"),
    ({"gravity": [0.0, -9.81]}, "gravity", "[0.0, -9.81]", "3 finite numbers"),
    ({"particles": {"count": True}}, "particles.count", "True", "integer"),
    ({"particles": {"count": 2.0}}, "particles.count", "2.0", "integer"),
    ({"particles": {"count": 0}}, "particles.count", "0", "[1, 50000000]"),
    ({"particles": {"count": 10**12}}, "particles.count", "1000000000000", "[1, 50000000]"),
    ({"particles": {"seed": -1}}, "particles.seed", "-1", ">= 0"),
    ({"particles": {"total_mass": 0}}, "particles.total_mass", "0", "> 0, or null"),
    ({"box": {"walls": ["x_min", "top"]}}, "box.walls[1]", "'top'", "x_min, x_max"),
    ({"box": {"walls": ["z_min", "z_min"]}}, "box.walls", "['z_min', 'z_min']", "distinct"),
    ({"box": {"walls": ["z_min", "z_max"]}}, "box.walls", "['z_min', 'z_max']",
     "box.upper[2] is null"),
    ({"box": {"lower": [None, 0, 0], "walls": ["x_min"]}}, "box.walls", "['x_min']",
     "box.lower[0] is null"),
    ({"box": {"upper": [0.7, 0.0, None]}}, "box.upper[1]", "0.0", "exceed box.lower[1] = 0.0"),
    ({"box": {"upper": [None, 0.6, None], "walls": []}}, "box.upper[0]", "None",
     "bounded on both sides"),
    ({"box": {"upper": [0.7, 0.05, None]}}, "particles.cell_size", "0.1",
     "at least one cell along y"),
    ({"particles": {"cell_size": 0.06}}, "particles.cell_size", "0.06",
     "2 * particles.radius_max = 0.07"),
    ({"integrator": {"dt": -1}}, "integrator.dt", "-1", '"auto" or a number > 0'),
    ({"integrator": {"dt": "fast"}}, "integrator.dt", "'fast'", '"auto" or a number > 0'),
    ({"integrator": {"scheme": "rk4"}}, "integrator.scheme", "'rk4'", "gear5 or verlet"),
    ({"integrator": {"dt_fraction": 1.5}}, "integrator.dt_fraction", "1.5", "(0, 1]"),
    ({"settle": {"snapshot_times": [1.0, 31.0]}}, "settle.snapshot_times[1]", "31.0",
     "settle.max_time = 30.0"),
    ({"settle": {"snapshot_times": [-1.0]}}, "settle.snapshot_times[0]", "-1.0", ">= 0"),
    ({"settle": {"sample_interval": 0.6}}, "settle.sample_interval", "0.6", "settle.window = 0.5"),
    ({"compact": {"sample_interval": 2.0}}, "compact.sample_interval", "2.0",
     "compact.duration = 1.0"),
    ({"compact": {"wall": "lid"}}, "compact.wall", "'lid'", "one of x_min"),
    ({"guard": {"max_overlap_fraction": 0}}, "guard.max_overlap_fraction", "0", "(0, 2)"),
    ({"guard": {"max_energy_jump": -1}}, "guard.max_energy_jump", "-1", "> 0"),
    ({"name": "a/b"}, "name", "'a/b'", "file names"),
    ({"engine": {"name": "yade"}}, "engine.name", "'yade'", "granular (this project's) or lammps"),
    ({"engine": {"name": "lammps"}}, "integrator.scheme", "'gear5'", "velocity Verlet"),
    ({"engine": {"ranks": 0}}, "engine.ranks", "0", "integer >= 1"),
    ({"engine": {"stiffness_tolerance": 0.5}}, "engine.stiffness_tolerance", "0.5", "(0, 0.1]"),
    (explicit([[0.1, 0.1, 0.1], [0.19, 0.1, 0.1]], walls=[]), "particles.explicit.position[0]",
     "[0.1, 0.1, 0.1]",
     "particles 0 and 1 overlap by 0.01 m, more than overlap_tolerance * smaller radius = "
     "1e-09 * 0.05 m"),
    (explicit([[0.1, 0.1, 0.1], [0.3, 0.1, 0.1]], velocity=[[0, 0, 0]] * 3),
     "particles.explicit.velocity",
     "[[0, 0, 0], [0, 0, 0], [0, 0, 0]]", "3 entries but particles.explicit.position has 2"),
    (explicit([[0.1, 0.1, 0.1], [0.3, 0.1, 0.1]], radius=[R, R, R]), "particles.explicit.radius",
     "[0.05, 0.05, 0.05]", "3 entries but particles.explicit.position has 2"),
    (explicit([[0.1, 0.1, 0.1], [0.3, 0.1, 0.04]]), "particles.explicit.position[1]",
     "[0.3, 0.1, 0.04]",
     "particle 1 (radius 0.05 m) penetrates wall 'z_min' at z = 0.0 by 0.01 m"),
    (explicit([[0.1, 0.1, 0.1]], walls=["x_max"])
     | {"box": {"upper": [0.12, 1, 1], "walls": ["x_max"]}},
     "particles.explicit.position[0]", "[0.1, 0.1, 0.1]",
     "penetrates wall 'x_max' at x = 0.12 by 0.03 m"),
    (explicit([[0.1, 0.1, 0.1]], radius=[-0.01]), "particles.explicit.radius[0]", "-0.01",
     "numbers > 0"),
    (explicit([[0.1, 0.1]]), "particles.explicit.position[0]", "[0.1, 0.1]", "[x, y, z] rows"),
    (explicit([]), "particles.explicit.position", "[]", "non-empty"),
    ({"particles": {"explicit": {"position": [[0, 0, 1]]}}}, "particles.explicit.radius", "",
     "is missing"),
    ({"particles": {"explicit": {"position": [[0, 0, 1]], "radius": 1, "mass": [1]}}},
     "particles.explicit.mass", "[1]", "unknown key"),
]


@pytest.mark.parametrize("overrides, key, shown, fragment", BAD,
                         ids=[f"{b[1]}={b[2]}"[:60] for b in BAD])
def test_refused_with_key_value_and_rule(overrides, key, shown, fragment):
    message = refusal(overrides)
    assert message.startswith(f"scene key '{key}'"), message
    assert (f"= {shown} is not allowed" in message
            or (not shown and "is missing" in message)), message
    assert fragment in message, message
    assert "\n" not in message and "Failed validating" not in message


def test_not_a_mapping_and_non_string_keys():
    assert "must be a mapping" in refusal([1, 2])
    assert "keys must be strings" in refusal({"material": {1: 2}})


# ---------------------------------------------------------------- explicit


def test_valid_two_sphere_scene_without_walls():
    ex = Scene.from_mapping(TWO_SPHERES).particles.explicit
    assert ex.position.shape == (2, 3) and ex.radius.tolist() == [R, R]  # scalar radius broadcast
    assert ex.velocity.tolist() == [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]
    assert ex.angular_velocity.tolist() == [[0.0] * 3] * 2 and ex.overlap_tolerance == 1e-9
    for a in (ex.position, ex.velocity, ex.radius, ex.angular_velocity):
        assert a.dtype == np.float64 and a.flags.c_contiguous and not a.flags.writeable


def test_explicit_accepts_numpy_and_honours_overlap_tolerance():
    pos = np.array([[0.1, 0.1, 0.1], [0.2 - 1e-6, 0.1, 0.1]])  # overlap 1e-6 m = 2e-5 of R
    assert "overlap by 1e-06 m" in refusal(explicit(pos, walls=[]))
    ok = Scene.from_mapping(explicit(pos, radius=np.float64(R), walls=[], overlap_tolerance=1e-4))
    assert ok.particles.explicit.position.tolist() == pos.tolist()
    # the same tolerance applies to walls: 1e-6 m into the floor
    assert "penetrates wall 'z_min'" in refusal(explicit([[0.1, 0.1, R - 1e-6]]))
    Scene.from_mapping(explicit([[0.1, 0.1, R - 1e-6]], overlap_tolerance=1e-4))
    Scene.from_mapping(explicit([[0.1, 0.1, R - 1e-6]], walls=[]))  # no floor, nothing to penetrate


def test_explicit_overlap_check_scales_to_many_particles():
    g = np.arange(20) * 2.5 * R
    # 8000 particles, gaps 0.5 R
    pos = np.stack(np.meshgrid(g, g, g + R, indexing="ij"), -1).reshape(-1, 3)
    pos[-1] = pos[19] + [0.0, 0.0, 1.5 * R]  # now overlaps particle 19 (top of a column) by 0.5 R
    start = time.perf_counter()
    message = refusal(explicit(pos))
    assert time.perf_counter() - start < 2.0
    assert "particles 19 and 7999 overlap by 0.025 m" in message
    pos[-1] = pos[19] + [0.0, 0.0, 2.0 * R]  # touching only: accepted
    assert Scene.from_mapping(explicit(pos)).n_particles == 8000


# ------------------------------------------------------------------ schema


def test_schema_is_strict_and_works_with_a_plain_validator():
    schema = yaml.safe_load(resources.files("granular.model").joinpath("scene.schema.yaml")
                            .read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    objects = []

    def walk(node):
        if isinstance(node, dict):
            if "properties" in node:
                objects.append(node)
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(schema)
    # (the six walls of wall_material.per_wall share one mapping, a YAML alias)
    assert len({id(o) for o in objects}) == 16          # (contact.tangential's mapping too)
    assert all(o.get("additionalProperties") is False for o in objects)
    assert all("description" in sub for o in objects for sub in o["properties"].values())
    plain = jsonschema.Draft202012Validator(schema)  # what the Snakemake workflow uses
    assert plain.is_valid(PAPER) and plain.is_valid(Scene.from_mapping(TWO_SPHERES).to_mapping())
    assert not plain.is_valid({"material": {"youngs_modulu": 1.0}})


# -------------------------------------------------------------- hypothesis


DEFAULT = Scene.from_mapping({}).to_mapping()


def _leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, path + (i,))
    else:
        yield path


# (contact.tangential's fields: its refusals are tests/engine/test_tangential_variants.py's)
LEAVES = [p for p in _leaves(DEFAULT) if p[:2] != ("contact", "tangential")]
NULLABLE = {("particles", "total_mass"), ("particles", "explicit"), ("box", "upper", 2),
            ("integrator", "max_impact_velocity"), ("integrator", "skin"),
            ("checkpoint", "interval"), ("integrator", "dt_fraction"), ("guard", "max_energy_jump"),
            ("engine", "ranks"),
            *(("wall_material", k) for k in ("youngs_modulus", "poisson_ratio", "shear_modulus",
                                             "friction", "damping_normal", "damping_tangential")),
            *(("wall_material", "per_wall", lb) for lb in WALL_LABELS)}
BOOLEAN = {("wall_material", "rigid")}
VALID_TEXT = {("name",): lambda t: re.fullmatch(r"[A-Za-z0-9_.-]+", t) is not None,
              ("integrator", "scheme"): lambda t: t in ("gear5", "verlet"),
              ("integrator", "dt"): lambda t: t == "auto",
              ("compact", "wall"): lambda t: t in WALL_LABELS,
              ("settle", "energy"): lambda t: t in ("total", "translational"),
              ("engine", "name"): lambda t: t in ("granular", "lammps")}


def _lt(x):  # any finite float < x, often just below x
    near = st.floats(min_value=x / 2 if x > 0 else x - 1, max_value=x)
    return (st.floats(max_value=x, allow_infinity=False) | near).filter(lambda v: v < x)


def _gt(x):  # any finite float > x, often just above x
    return (st.floats(min_value=x, allow_infinity=False)
            | st.floats(min_value=x, max_value=2 * x + 1)).filter(lambda v: v > x)


_NONPOS = st.floats(max_value=0.0, allow_nan=False, allow_infinity=False)
OUT_OF_RANGE = {
    ("particles", "count"): st.integers(max_value=0) | st.integers(min_value=50_000_001),
    ("particles", "seed"): st.integers(max_value=-1),
    ("particles", "radius_min"): _NONPOS | _gt(0.035),
    ("particles", "radius_max"): _lt(0.030) | _gt(0.05),
    ("particles", "total_mass"): _NONPOS,
    ("particles", "cell_size"): _lt(0.07) | _gt(0.61),
    ("particles", "max_speed"): _lt(0.0),
    ("material", "density"): _NONPOS,
    ("material", "youngs_modulus"): _NONPOS,
    ("material", "shear_modulus"): _NONPOS,
    ("material", "poisson_ratio"): (st.floats(max_value=-1, allow_infinity=False)
                                    | st.floats(min_value=0.5, allow_infinity=False)),
    ("contact", "alpha"): st.floats(allow_nan=False, allow_infinity=False).filter(
        lambda v: v not in (1.0, 1.5)),
    ("contact", "friction"): _lt(0.0),
    ("contact", "damping_normal"): _lt(0.0),
    ("contact", "damping_tangential"): _lt(0.0),
    ("box", "lower", 0): _gt(0.61),
    ("box", "lower", 1): _gt(0.51),
    ("box", "upper", 0): _lt(0.09),
    ("box", "upper", 1): _lt(0.09),
    ("box", "upper", 2): _NONPOS,
    ("integrator", "dt"): _NONPOS,
    ("integrator", "dt_fraction"): _NONPOS | _gt(1.0),
    ("integrator", "max_impact_velocity"): _NONPOS,
    ("checkpoint", "interval"): _NONPOS,
    ("integrator", "skin"): _NONPOS,
    ("settle", "kinetic_energy_threshold"): _NONPOS,
    ("settle", "window"): _lt(0.01),
    ("settle", "max_time"): _lt(1.0),
    ("settle", "sample_interval"): _NONPOS | _gt(0.5),
    ("settle", "snapshot_times", 0): _lt(0.0) | _gt(30.0),
    ("compact", "duration"): _lt(0.01),
    ("compact", "sample_interval"): _NONPOS | _gt(1.0),
    ("guard", "max_overlap_fraction"): _NONPOS | _gt(2.0) | st.just(2.0),
    ("guard", "max_energy_jump"): _NONPOS,
    ("wall_material", "youngs_modulus"): _NONPOS,
    ("wall_material", "shear_modulus"): _NONPOS,
    ("wall_material", "poisson_ratio"): st.floats(max_value=-1, allow_infinity=False)
    | st.floats(min_value=0.5, allow_infinity=False),
    ("wall_material", "friction"): _lt(0.0),
    ("wall_material", "damping_normal"): _lt(0.0),
    ("wall_material", "damping_tangential"): _lt(0.0),
}
NUMBERS = st.integers() | st.floats(allow_nan=False, allow_infinity=False)


def _bad_value(path):
    default = DEFAULT
    for part in path:
        default = default[part]
    options = [st.sampled_from([math.nan, math.inf, -math.inf]),
               st.dictionaries(st.sampled_from(["a", "bad key"]), st.integers(), min_size=1),
               st.lists(st.text(max_size=3), min_size=1)]
    if path not in BOOLEAN:
        options.append(st.booleans())
    if path not in NULLABLE:
        options.append(st.none())
    if isinstance(default, str):
        valid = VALID_TEXT.get(path, lambda t: t in WALL_LABELS)  # the rest are box.walls entries
        options.append(st.text(max_size=8).filter(lambda t: not valid(t)))
        if path != ("integrator", "dt"):
            options.append(NUMBERS)
    else:
        options.append(st.text(max_size=8))
    if isinstance(default, int) and path not in BOOLEAN:
        options.append(st.floats() | st.integers(-5, 5).map(float))  # even 3.0 is not an integer
    if path == ("particles", "explicit"):
        options.append(NUMBERS)
    wrong_type = st.one_of(options)
    # half out of range
    return st.one_of(OUT_OF_RANGE[path], wrong_type) if path in OUT_OF_RANGE else wrong_type


def test_leaf_list_covers_every_section():
    assert len(LEAVES) == 66 and {p[0] for p in LEAVES} == set(PAPER)


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_any_bad_leaf_gives_a_scene_error(data):
    path = data.draw(st.sampled_from(LEAVES), label="path")
    value = data.draw(_bad_value(path), label="value")
    mapping = copy.deepcopy(DEFAULT)
    node = mapping
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    message = refusal(mapping)
    assert message.startswith("scene key '") and path[0] in message, message


def test_a_box_too_wide_for_the_cell_grid_is_a_clear_error():
    """A box whose extent over the cell size is not finite (found by the config fuzz test)
    names the key instead of overflowing in math.floor."""
    with pytest.raises(ValueError, match=r"box.upper\[0\].*not a finite number of cells"):
        Scene.from_mapping({"box": {"lower": [-1.7e308, 0.0, 0.0], "upper": [1.7e308, 0.6, None]}})


def test_a_settling_rule_stops_after_another_only_where_its_condition_implies_the_other():
    """Lower threshold, longer window, the total energy after the translational (which it
    bounds): stops after. A higher threshold, a shorter window, the translational after the
    total, or another sampling, maximum time or snapshot: does not."""
    def rule(**settle):
        return Scene.from_mapping({"settle": settle}).settle
    base = rule(kinetic_energy_threshold=1e-4, energy="translational", window=0.5)
    assert base.stops_after(base)
    for later in (rule(kinetic_energy_threshold=1e-5, energy="translational", window=0.5),
                  rule(kinetic_energy_threshold=1e-4, energy="total", window=0.5),
                  rule(kinetic_energy_threshold=1e-4, energy="translational", window=0.8)):
        assert later.stops_after(base) and not base.stops_after(later)
    assert not rule(kinetic_energy_threshold=1e-4, energy="translational",
                    window=0.5).stops_after(rule(kinetic_energy_threshold=1e-4, energy="total",
                                                 window=0.5))
    for other in (rule(kinetic_energy_threshold=1e-5, energy="translational", window=0.5,
                       max_time=20.0),
                  rule(kinetic_energy_threshold=1e-5, energy="translational", window=0.5,
                       sample_interval=0.02),
                  rule(kinetic_energy_threshold=1e-5, energy="translational", window=0.5,
                       snapshot_times=[0.5]),
                  rule(kinetic_energy_threshold=1e-5, energy="translational", window=0.4)):
        assert not other.stops_after(base)
