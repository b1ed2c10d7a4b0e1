"""Validated scene parameters for the granular DEM engine.

Units are SI throughout: metres, kilograms, seconds (hence m/s, m/s^2, Pa, kg/m^3,
J, rad/s and 1/s for damping rates).

A scene is read from a mapping (``Scene.from_mapping``) or a YAML file
(``Scene.from_yaml``). Its structure, types, ranges and defaults come from the JSON
schema ``granular/model/scene.schema.yaml`` (Draft 2020-12, shared with the
Snakemake workflow); the physical cross-checks that a schema cannot express are done
here. Every failure raises ``SceneError`` with one message naming the key path, the
offending value and what is allowed. The defaults are the frictionless scene of
Balevicius & Markauskas (2007). Build scenes through ``from_mapping``/``from_yaml``/
``updated``: constructing the dataclasses directly skips validation.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass, fields, is_dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import yaml

from .mapping import deep_merge
from .materials import wall_properties
from .timestep import default_dt_fraction

WALL_LABELS = ("x_min", "x_max", "y_min", "y_max", "z_min", "z_max")
"""The six box walls, in the order of every wall dimension (a wall index is into this)."""
_EXPLICIT_ARRAYS = ("position", "velocity", "radius", "angular_velocity")


class SceneError(ValueError):
    """A scene mapping or file that is malformed or physically inconsistent."""


def wall_sign(label):
    """+1 for a lower wall (``x_min``, ...), -1 for an upper one: the sign of its inward
    normal along its axis, so that a wall at coordinate ``x`` is the plane ``n . r = sign x``."""
    return 1.0 if label.endswith("min") else -1.0


def wall_normal(label):
    """Inward unit normal of a box wall label, e.g. ``z_min`` -> (0, 0, 1)."""
    n = np.zeros(3)
    n["xyz".index(label[0])] = wall_sign(label)
    return n


# --------------------------------------------------------------------------- data


@dataclass(frozen=True, eq=False)
class Explicit:
    """Hand-placed particles; arrays are read-only float64.

    position (N, 3) m, velocity (N, 3) m/s, radius (N,) m, angular_velocity (N, 3)
    rad/s; overlap_tolerance: allowed initial overlap (particle-particle and
    particle-wall) as a fraction of the smaller radius.
    """

    position: np.ndarray
    velocity: np.ndarray
    radius: np.ndarray
    angular_velocity: np.ndarray
    overlap_tolerance: float

    @property
    def n(self) -> int:
        """Number of particles N."""
        return len(self.radius)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Explicit):
            return NotImplemented
        return self.overlap_tolerance == other.overlap_tolerance and all(
            np.array_equal(getattr(self, k), getattr(other, k)) for k in _EXPLICIT_ARRAYS
        )

    def __hash__(self) -> int:
        return hash((self.overlap_tolerance,
                     *(getattr(self, k).tobytes() for k in _EXPLICIT_ARRAYS)))


@dataclass(frozen=True)
class Particles:
    """The particles: generated one per cubic grid cell, or hand-placed (``explicit``).

    count: number of generated particles; radius_min, radius_max: radius range (m);
    total_mass: kg the generated particle masses are scaled to, or None to use the density
    as is (explicit particles always keep the density);
    cell_size: grid cell edge (m); max_speed: initial speeds uniform in [0, max_speed]
    (m/s); seed: random seed; explicit: hand-placed particles, or None to generate.
    """

    count: int
    radius_min: float
    radius_max: float
    total_mass: float | None
    cell_size: float
    max_speed: float
    seed: int
    explicit: Explicit | None


@dataclass(frozen=True)
class Material:
    """Elastic material: density (kg/m^3), youngs_modulus (Pa), poisson_ratio (-),
    shear_modulus (Pa)."""

    density: float
    youngs_modulus: float
    poisson_ratio: float
    shear_modulus: float


@dataclass(frozen=True)
class Tangential:
    """The variant of the tangential law (docs/physics.md, "Tangential law variants"): the
    Coulomb cap's normal force ``cap`` ("total" |F_n^e + F_n^v|, "elastic" |F_n^e|,
    "repulsive" max(F_n^e + F_n^v, 0)); whether the dashpot counts toward the cap
    (``dashpot_in_cap``); how the history is turned into the tangent plane (``history``:
    "rotate_keep_length" or "project") and rescaled while sliding (``rescale``: "spring" or
    "total"); the stiffness (``stiffness``: "mindlin", kt sqrt(R_ij h), or "ratio",
    ``stiffness_ratio`` times the normal secant stiffness F_n^e/h; the ratio None for
    mindlin). The default is this project's law (:data:`TANGENTIAL_PRESETS` ``granular``)."""

    cap: str = "total"
    dashpot_in_cap: bool = True
    history: str = "rotate_keep_length"
    rescale: str = "spring"
    stiffness: str = "mindlin"
    stiffness_ratio: float | None = None

    @property
    def preset(self) -> str | None:
        """The preset these fields are, or None for a combination of no preset."""
        return next((k for k, v in TANGENTIAL_PRESETS.items() if v == self), None)


TANGENTIAL_PRESETS = {
    "granular": Tangential(),
    "lammps": Tangential(rescale="total"),
    "liggghts": Tangential(dashpot_in_cap=False, history="project"),
    "yade": Tangential(cap="repulsive", dashpot_in_cap=False),
}
"""The presets of ``contact.tangential``: this project's law and the structure of the
tangential law of LAMMPS' ``tangential mindlin``, LIGGGHTS' ``tangential_model history`` and
YADE's ``Law2_ScGeom_ViscElPhys_Basic`` (docs/physics.md, "Tangential law variants"; each
keeps the Mindlin stiffness, which ``stiffness: ratio`` replaces)."""

LAMMPS_TANGENTIAL = (TANGENTIAL_PRESETS["granular"], TANGENTIAL_PRESETS["lammps"])
"""The tangential laws ``engine.name: lammps`` runs (:mod:`granular.lammps.deck`): LAMMPS'
``tangential mindlin`` is the preset lammps exactly, and this project's default mapped onto it
with the sliding rule docs/lammps.md states."""

DEFAULT_TANGENTIAL = TANGENTIAL_PRESETS["granular"]
"""This project's tangential law: a scene that has it keeps the ids it had before the key
existed (:func:`granular.pipeline.params.parameters` leaves ``contact.tangential`` out)."""


@dataclass(frozen=True)
class Contact:
    """Contact law: alpha 1.0 (Hooke) or 1.5 (Hertz); friction coefficient mu (-);
    damping_normal gamma_n and damping_tangential gamma_t (1/s); tangential, the variant of
    the tangential law (:class:`Tangential`)."""

    alpha: float
    friction: float
    damping_normal: float
    damping_tangential: float
    tangential: Tangential = DEFAULT_TANGENTIAL


@dataclass(frozen=True)
class Box:
    """Domain corners lower/upper (m; None = unbounded on that side) and the walls present."""

    lower: tuple[float | None, float | None, float | None]
    upper: tuple[float | None, float | None, float | None]
    walls: tuple[str, ...]

    def bound(self, label: str) -> float | None:
        """Coordinate (m) of the plane of wall ``label`` (one of WALL_LABELS), None if unbounded."""
        if label not in WALL_LABELS:
            raise ValueError(f"unknown wall label {label!r}; "
                             f"expected one of {', '.join(WALL_LABELS)}")
        return (self.lower if label.endswith("min") else self.upper)["xyz".index(label[0])]


@dataclass(frozen=True)
class WallOwn:
    """One wall's own material (``wall_material.per_wall.<label>``): each key None leaves it to
    :class:`WallMaterial`. Units as there."""

    youngs_modulus: float | None
    poisson_ratio: float | None
    shear_modulus: float | None
    friction: float | None
    damping_normal: float | None
    damping_tangential: float | None
    rigid: bool | None


@dataclass(frozen=True)
class PerWall:
    """The walls' own materials by label (None: the wall takes :class:`WallMaterial`)."""

    x_min: WallOwn | None
    x_max: WallOwn | None
    y_min: WallOwn | None
    y_max: WallOwn | None
    z_min: WallOwn | None
    z_max: WallOwn | None


@dataclass(frozen=True)
class WallMaterial(WallOwn):
    """The walls' material (:mod:`granular.model.materials`): the keys of :class:`WallOwn`,
    youngs_modulus, shear_modulus (Pa), poisson_ratio, the particle-wall friction
    coefficient and damping rates damping_normal, damping_tangential (1/s), each None for
    the particles' value, and rigid (a bool here: the walls do not deform); per_wall: the
    overrides by wall label."""

    per_wall: PerWall


@dataclass(frozen=True)
class Integrator:
    """Time integration: scheme 'gear5' or 'verlet'; dt in s or 'auto'; dt_fraction of the
    shortest contact period used when dt is 'auto', None for the scheme's
    :data:`granular.model.timestep.DEFAULT_DT_FRACTION` (:attr:`auto_fraction`);
    max_impact_velocity (m/s) for the Hertz auto dt, None = estimated by the engine; skin (m)
    of the Verlet list at rest (widened up to 3x while particles move fast), None = engine
    default (0.3 R_max)."""

    scheme: str
    dt: float | str
    dt_fraction: float | None
    max_impact_velocity: float | None
    skin: float | None

    @property
    def auto_fraction(self) -> float:
        """The fraction of the contact period ``dt: auto`` takes: dt_fraction, else the
        scheme's default (kept apart so that a scene updated to another scheme gets that
        scheme's default)."""
        return default_dt_fraction(self.scheme) if self.dt_fraction is None else self.dt_fraction


@dataclass(frozen=True)
class Settle:
    """Settling under gravity: settled when the kinetic energy (``energy``: "total", of
    translation and rotation, or "translational") stays below kinetic_energy_threshold (J)
    over the trailing window (s); gives up after max_time (s); samples every
    sample_interval (s); snapshots at snapshot_times (s)."""

    kinetic_energy_threshold: float
    window: float
    max_time: float
    sample_interval: float
    snapshot_times: tuple[float, ...]
    energy: str = "total"

    @property
    def window_samples(self) -> int:
        """The samples of the trailing window (at least one)."""
        return max(1, int(round(self.window / self.sample_interval)))

    def settled(self, judged) -> bool:
        """Whether the energies ``judged`` (J, one per sample, the first at t = 0) stay below
        the threshold over the trailing window."""
        w = self.window_samples
        return len(judged) > w and max(judged[-w - 1:]) < self.kinetic_energy_threshold

    def done(self, time, dt, judged) -> bool:
        """Whether a run at ``time`` (s) with step ``dt`` (s) has settled: :meth:`settled`, and
        not before the window or the last snapshot time."""
        return (time >= max(self.window, *self.snapshot_times, 0.0) - 0.5 * dt
                and self.settled(judged))

    def stops_after(self, other) -> bool:
        """Whether, on one trajectory sampled alike, this rule is :meth:`done` nowhere
        ``other`` is not: a lower or equal threshold, a window as long or longer, and the
        same energy or ``other`` judging the translational part (which the total bounds).
        So this settling stops at or after ``other``'s and can continue from its end."""
        return (self.max_time == other.max_time
                and self.sample_interval == other.sample_interval
                and self.snapshot_times == other.snapshot_times
                and self.window >= other.window
                and self.window_samples >= other.window_samples
                and self.kinetic_energy_threshold <= other.kinetic_energy_threshold
                and other.energy in (self.energy, "translational"))


@dataclass(frozen=True)
class Compact:
    """Compaction: wall (a WALL_LABELS label, placed by the engine at the highest particle)
    moves at velocity (m/s, along its axis) for duration (s), sampled every sample_interval (s)."""

    wall: str
    velocity: float
    duration: float
    sample_interval: float


@dataclass(frozen=True)
class Guard:
    """Run guard: an overlap above max_overlap_fraction of the smaller radius stops the run,
    and so does a rise of the mechanical energy less the walls' work above max_energy_jump of
    the largest kinetic + elastic energy (None: no energy guard)."""

    max_overlap_fraction: float
    max_energy_jump: float | None


@dataclass(frozen=True)
class Checkpoint:
    """Checkpoints of long stages: the full state every interval (s of simulated time), or
    none when interval is None."""

    interval: float | None


@dataclass(frozen=True)
class Engine:
    """Which code runs the simulating stages: ``name`` "granular" (this project's engine) or
    "lammps" (:mod:`granular.lammps`, velocity Verlet only) on ``ranks`` MPI ranks (None:
    the job's threads), its Hooke stiffnesses binned into atom types within the relative
    ``stiffness_tolerance`` between particles and ``wall_stiffness_tolerance`` against
    walls."""

    name: str = "granular"
    ranks: int | None = None
    stiffness_tolerance: float = 1.0e-3
    wall_stiffness_tolerance: float = 1.0e-2


DEFAULT_ENGINE = Engine()
"""This project's engine: a scene that runs on it keeps the ids it had before the engine
section existed (:func:`granular.pipeline.params.parameters` leaves the section out)."""


@dataclass(frozen=True)
class Scene:
    """A complete, validated scene. gravity is (gx, gy, gz) in m/s^2."""

    name: str
    particles: Particles
    material: Material
    contact: Contact
    box: Box
    wall_material: WallMaterial
    gravity: tuple[float, float, float]
    integrator: Integrator
    settle: Settle
    compact: Compact
    guard: Guard
    checkpoint: Checkpoint
    engine: Engine = DEFAULT_ENGINE

    @property
    def wall_labels(self) -> tuple[str, ...]:
        """The walls a run of this scene may have: the box's and the compacting wall."""
        return tuple(dict.fromkeys(self.box.walls + (self.compact.wall,)))

    @property
    def frictional(self) -> bool:
        """True when a friction coefficient is > 0: the particles' or any wall's."""
        return self.contact.friction > 0 or any(
            (wall_properties(self, lb)["friction"] or 0.0) > 0 for lb in self.wall_labels)

    @property
    def n_particles(self) -> int:
        """Number of particles: N of the explicit particles, else particles.count."""
        ex = self.particles.explicit
        return ex.n if ex is not None else self.particles.count

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> Scene:
        """Validate a (partial) scene mapping, fill defaults and build the Scene.

        The mapping is not modified; tuples and numpy arrays/scalars are accepted as values.
        """
        if not isinstance(mapping, Mapping):
            raise SceneError(f"scene = {_show(mapping)} is not allowed: "
                             "a scene must be a mapping of sections")
        data = _plain(mapping, [])
        validator = _validator()
        # validating also fills in the defaults
        error = jsonschema.exceptions.best_match(validator.iter_errors(data))
        if error is not None:
            raise _schema_error(error, validator.schema)
        scene = _build(data)
        _check(scene)
        return scene

    @classmethod
    def from_yaml(cls, path: str | Path) -> Scene:
        """Read a scene from a YAML file (an empty file gives the defaults).

        Floats such as 3e5 and 0.3e6 are read as numbers (YAML 1.2), and duplicate keys
        are refused. A missing or unreadable file raises SceneError naming it.
        """
        try:
            text = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise SceneError(f"scene file {str(path)!r} cannot be read: {exc}") from None
        try:
            data = yaml.load(text, Loader=_Loader)
        except yaml.YAMLError as exc:
            raise SceneError(f"scene file {str(path)!r} is not valid YAML: {exc}") from None
        return cls.from_mapping({} if data is None else data)

    def to_mapping(self) -> dict[str, Any]:
        """The fully defaulted scene as plain JSON-serialisable Python (dict, list, float, int,
        str, None)."""
        return _jsonable(self)

    def updated(self, overrides: Mapping[str, Any]) -> Scene:
        """A new scene: ``overrides`` deep-merged into this one, then validated again.

        Mappings merge key by key; any other value (lists included) replaces. An
        ``particles.explicit`` mapping replaces the explicit block as a whole, because its
        arrays must agree in length, and so does a ``contact.tangential`` mapping, whose
        fields are over its own preset (granular unless it names one), not this scene's.
        """
        if not isinstance(overrides, Mapping):
            raise SceneError(f"scene overrides = {_show(overrides)} are not allowed: "
                             "overrides must be a mapping")
        return Scene.from_mapping(deep_merge(self.to_mapping(), overrides,
                                             replace=(("particles", "explicit"),
                                                      ("contact", "tangential"))))


# ----------------------------------------------------------------- schema, errors


def _key(path) -> str:
    """'material.poisson_ratio', 'box.walls[1]' from a path of keys and list indices."""
    if isinstance(path, str):
        return path
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _show(value: Any) -> str:
    text = repr(value.tolist() if isinstance(value, np.ndarray) else value)
    return text if len(text) <= 80 else text[:76] + " ..."


def _fail(path, value: Any, allowed: str) -> SceneError:
    return SceneError(f"scene key '{_key(path)}' = {_show(value)} is not allowed: {allowed}")


def _plain(value: Any, path: list) -> Any:
    """Copy into plain dict/list/scalars; refuse non-string keys and non-finite numbers."""
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                where = f"scene key '{_key(path)}'" if path else "the scene"
                raise SceneError(f"{where} has the key {k!r}, which is not allowed: "
                                 "keys must be strings")
            out[k] = _plain(v, path + [k])
        return out
    if isinstance(value, (np.ndarray, np.generic)):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v, path + [i]) for i, v in enumerate(value)]
    if (isinstance(value, float) and not math.isfinite(value)) or (
        isinstance(value, int) and not isinstance(value, bool) and abs(value) > sys.float_info.max
    ):
        raise _fail(path, value, "numbers must be finite (NaN and infinity are refused)")
    return value


@cache
def defaults() -> "Scene":
    """The scene of the schema's defaults alone (where code needs a default that a scene
    has switched off, e.g. the energy guard's allowance)."""
    return Scene.from_mapping({})


@cache
def _validator() -> jsonschema.protocols.Validator:
    """Draft 2020-12 validator for the scene schema that fills `default:` values in place
    and counts only true ints (not 2.0, not bools) as integers."""
    text = (resources.files("granular.model").joinpath("scene.schema.yaml")
            .read_text(encoding="utf-8"))
    schema = yaml.load(text, Loader=_Loader)
    base = jsonschema.Draft202012Validator   # the schema's own validity is a test's to check
    check_properties = base.VALIDATORS["properties"]

    def properties_with_defaults(validator, properties, instance, schema):
        if validator.is_type(instance, "object"):
            for key, sub in properties.items():
                if "default" in sub:
                    instance.setdefault(key, copy.deepcopy(sub["default"]))
        yield from check_properties(validator, properties, instance, schema)

    types = base.TYPE_CHECKER.redefine(
        "integer", lambda _, x: isinstance(x, int) and not isinstance(x, bool))
    cls = jsonschema.validators.extend(base, {"properties": properties_with_defaults},
                                       type_checker=types)
    return cls(schema)


def _schema_error(error: jsonschema.ValidationError, schema: dict) -> SceneError:
    path = list(error.absolute_path)
    if error.validator == "additionalProperties":
        known = list(error.schema.get("properties", {}))
        extra = next(k for k in error.instance if k not in known)
        close = difflib.get_close_matches(extra, known, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        where = f"in '{_key(path)}'" if path else "at the top level"
        return _fail(path + [extra], error.instance[extra],
                     f"unknown key{hint}; the keys allowed {where} are: {', '.join(known)}")
    if error.validator == "required":
        missing = next(k for k in error.validator_value if k not in error.instance)
        return SceneError(f"scene key '{_key(path + [missing])}' is missing: "
                          f"it is required when '{_key(path)}' is given")
    # The rule is the description of the innermost schema on the failing schema path.
    node, allowed = schema, "see granular/model/scene.schema.yaml"
    for part in error.absolute_schema_path:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            break
        if isinstance(node, dict) and isinstance(node.get("description"), str):
            allowed = node["description"]
    if not path:
        return SceneError(f"scene = {_show(error.instance)} is not allowed: {allowed}")
    return _fail(path, error.instance, allowed)


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """SafeLoader that reads 1e-3 / 0.3e6 as floats (YAML 1.2) and refuses duplicate keys;
    libyaml's parser where PyYAML has it (the schema takes a tenth of the time to read)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _construct_mapping(loader: _Loader, node: yaml.MappingNode) -> dict:
    keys = [k.value for k, _ in node.value if isinstance(k, yaml.ScalarNode)]
    seen: set[str] = set()
    for key in keys:
        if key in seen:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}",
                                                    node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=True)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


# ------------------------------------------------------------ build and checks


def _opt(value: Any) -> float | None:
    return None if value is None else float(value)


def _build(d: dict) -> Scene:
    """Scene from a schema-valid, defaulted plain mapping."""
    p, m, c, b, i, s, k = (d[x] for x in ("particles", "material", "contact", "box", "integrator",
                                          "settle", "compact"))
    return Scene(
        name=d["name"],
        particles=Particles(
            count=p["count"],
            radius_min=float(p["radius_min"]),
            radius_max=float(p["radius_max"]),
            total_mass=_opt(p["total_mass"]),
            cell_size=float(p["cell_size"]),
            max_speed=float(p["max_speed"]),
            seed=p["seed"],
            explicit=None if p["explicit"] is None else _explicit(p["explicit"]),
        ),
        material=Material(**{key: float(v) for key, v in m.items()}),
        contact=Contact(**{key: float(v) for key, v in c.items() if key != "tangential"},
                        tangential=_tangential(c["tangential"])),
        box=Box(tuple(map(_opt, b["lower"])), tuple(map(_opt, b["upper"])), tuple(b["walls"])),
        wall_material=_wall_material(d["wall_material"]),
        gravity=tuple(map(float, d["gravity"])),
        integrator=Integrator(
            scheme=i["scheme"],
            dt=i["dt"] if i["dt"] == "auto" else float(i["dt"]),
            dt_fraction=_opt(i["dt_fraction"]),
            max_impact_velocity=_opt(i["max_impact_velocity"]),
            skin=_opt(i["skin"]),
        ),
        settle=Settle(
            kinetic_energy_threshold=float(s["kinetic_energy_threshold"]),
            window=float(s["window"]),
            max_time=float(s["max_time"]),
            sample_interval=float(s["sample_interval"]),
            snapshot_times=tuple(map(float, s["snapshot_times"])),
            energy=s["energy"],
        ),
        compact=Compact(k["wall"], float(k["velocity"]), float(k["duration"]),
                        float(k["sample_interval"])),
        guard=Guard(float(d["guard"]["max_overlap_fraction"]),
                    _opt(d["guard"]["max_energy_jump"])),
        checkpoint=Checkpoint(_opt(d["checkpoint"]["interval"])),
        engine=Engine(d["engine"]["name"], d["engine"]["ranks"],
                      float(d["engine"]["stiffness_tolerance"]),
                      float(d["engine"]["wall_stiffness_tolerance"])),
    )


def _tangential(value: str | dict) -> Tangential:
    """The :class:`Tangential` of a schema-valid ``contact.tangential``: a preset's fields,
    with those a mapping gives beside its ``preset`` (default granular) over them; a
    combination that means nothing is refused naming the key."""
    where = "contact.tangential"
    if isinstance(value, str):
        return TANGENTIAL_PRESETS[value]
    given = {k: v for k, v in value.items() if k != "preset"}
    base = TANGENTIAL_PRESETS[value.get("preset", "granular")]
    if "stiffness_ratio" in given and given["stiffness_ratio"] is not None:
        given["stiffness_ratio"] = float(given["stiffness_ratio"])
    t = Tangential(**{**{f.name: getattr(base, f.name) for f in fields(base)}, **given})
    if t.stiffness == "ratio" and t.stiffness_ratio is None:
        raise _fail(f"{where}.stiffness", t.stiffness,
                    f"stiffness: ratio needs {where}.stiffness_ratio (k_t over the normal "
                    "secant stiffness, a number > 0)")
    if t.stiffness != "ratio" and t.stiffness_ratio is not None:
        raise _fail(f"{where}.stiffness_ratio", t.stiffness_ratio,
                    f"a stiffness ratio is only taken with {where}.stiffness: ratio (it is "
                    f"{t.stiffness!r}); leave it out or set stiffness: ratio")
    if t.rescale == "total" and not t.dashpot_in_cap:
        raise _fail(f"{where}.rescale", t.rescale,
                    f"with {where}.dashpot_in_cap: false the dashpot has no part in the capped "
                    "force, so the spring alone is held at the cap: use rescale: spring")
    return t


def _wall_material(d: dict) -> WallMaterial:
    """WallMaterial of a defaulted ``wall_material`` mapping."""
    def own(w):
        return None if w is None else WallOwn(**{k: _opt(w[k]) for k in _WALL_KEYS},
                                               rigid=w["rigid"])
    return WallMaterial(**{k: _opt(d[k]) for k in _WALL_KEYS}, rigid=d["rigid"],
                        per_wall=PerWall(**{lb: own(d["per_wall"][lb]) for lb in WALL_LABELS}))


_WALL_KEYS = ("youngs_modulus", "poisson_ratio", "shear_modulus", "friction", "damping_normal",
              "damping_tangential")


def _explicit(d: dict) -> Explicit:
    """Explicit particles with consistent lengths (broadcasting a scalar radius)."""
    position = np.array(d["position"], dtype=np.float64)
    n = len(position)

    def sized(key: str, shape: tuple, value: Any) -> np.ndarray:
        arr = np.array(value, dtype=np.float64).reshape(shape)  # empty list -> (0, 3)
        if len(arr) != n:
            raise _fail(f"particles.explicit.{key}", value,
                        f"it has {len(arr)} entries but particles.explicit.position has {n}; "
                        "give one per particle")
        arr.flags.writeable = False
        return arr

    position.flags.writeable = False
    r = d["radius"]
    return Explicit(
        position=position,
        velocity=sized("velocity", (-1, 3), d.get("velocity", np.zeros((n, 3)))),
        radius=sized("radius", (-1,), r if isinstance(r, list) else [r] * n),
        angular_velocity=sized("angular_velocity", (-1, 3),
                               d.get("angular_velocity", np.zeros((n, 3)))),
        overlap_tolerance=float(d["overlap_tolerance"]),
    )


def _check(scene: Scene) -> None:
    """Physical cross-checks that the schema cannot express."""
    p, b, st, co = scene.particles, scene.box, scene.settle, scene.compact
    if p.radius_max < p.radius_min:
        raise _fail("particles.radius_max", p.radius_max,
                    f"it must be >= particles.radius_min = {p.radius_min}")
    for a, axis in enumerate("xyz"):
        lo, hi = b.lower[a], b.upper[a]
        if lo is not None and hi is not None and not lo < hi:
            raise _fail(f"box.upper[{a}]", hi,
                        f"the {axis} upper bound must exceed box.lower[{a}] = {lo}")
    for wall in b.walls:
        if b.bound(wall) is None:
            side = "box.lower" if wall.endswith("min") else "box.upper"
            raise _fail("box.walls", list(b.walls),
                        f"wall '{wall}' needs a bound, but {side}[{'xyz'.index(wall[0])}] is null "
                        "(unbounded)")
    if p.explicit is None:
        if p.cell_size < 2 * p.radius_max:
            raise _fail("particles.cell_size", p.cell_size,
                        f"it must be >= 2 * particles.radius_max = {2 * p.radius_max}, "
                        "else generated particles overlap")
        for a, axis in ((0, "x"), (1, "y")):
            lo, hi = b.lower[a], b.upper[a]
            if lo is None or hi is None:
                key = "box.lower" if lo is None else "box.upper"
                raise _fail(f"{key}[{a}]", None,
                            f"generated particles (particles.explicit is null) need the {axis} "
                            "axis bounded on both sides for the cell grid")
            if not math.isfinite((hi - lo) / p.cell_size):
                raise _fail(f"box.upper[{a}]", hi,
                            f"the cell grid along {axis} overflows: box.upper[{a}] - "
                            f"box.lower[{a}] = {hi - lo} m over particles.cell_size = "
                            f"{p.cell_size} m is not a finite number of cells")
            # same rounding as generate.grid_centres
            if math.floor((hi - lo) / p.cell_size + 1e-9) < 1:
                raise _fail("particles.cell_size", p.cell_size,
                            f"the cell grid needs at least one cell along {axis}, but "
                            f"box.upper[{a}] - box.lower[{a}] = {hi - lo} m")
    else:
        _check_explicit(p.explicit, b)
    if st.sample_interval > st.window:
        raise _fail("settle.sample_interval", st.sample_interval,
                    f"it must be <= settle.window = {st.window}")
    for j, t in enumerate(st.snapshot_times):
        if t > st.max_time:
            raise _fail(f"settle.snapshot_times[{j}]", t,
                        f"snapshot times must be <= settle.max_time = {st.max_time}")
    if co.sample_interval > co.duration:
        raise _fail("compact.sample_interval", co.sample_interval,
                    f"it must be <= compact.duration = {co.duration}")
    _check_wall_material(scene)
    if scene.engine.name == "lammps" and scene.integrator.scheme != "verlet":
        raise _fail("integrator.scheme", scene.integrator.scheme,
                    "engine.name = lammps integrates with velocity Verlet (LAMMPS has no "
                    "Gear predictor-corrector): set integrator.scheme: verlet")
    t = scene.contact.tangential
    if scene.engine.name == "lammps" and t not in LAMMPS_TANGENTIAL:
        raise _fail("contact.tangential", t.preset or _jsonable(t),
                    "engine.name = lammps runs the tangential law as pair_style granular's "
                    "tangential mindlin, which caps spring + dashpot at mu |F_n^e + F_n^v| and "
                    "keeps them there while sliding (the preset lammps), or as this project's "
                    "default law mapped onto it (docs/lammps.md); LAMMPS has no other variant "
                    "of these: use contact.tangential: lammps or granular")


def _check_wall_material(scene: Scene) -> None:
    """A rigid wall has no moduli, and a wall's own material names a wall the scene has."""
    wm = scene.wall_material
    levels = [("wall_material", wm, wm.rigid, "wall_material")] + [
        (f"wall_material.per_wall.{lb}", own, wm.rigid if own.rigid is None else own.rigid,
         "wall_material" if own.rigid is None else f"wall_material.per_wall.{lb}")
        for lb in WALL_LABELS if (own := getattr(wm.per_wall, lb)) is not None]
    for where, m, rigid, said in levels:
        for k in ("youngs_modulus", "poisson_ratio", "shear_modulus"):
            if rigid and getattr(m, k) is not None:
                raise _fail(f"{where}.{k}", getattr(m, k),
                            f"a rigid wall ({said}.rigid: true) does not deform and takes no "
                            f"{k}; give one or set {where}.rigid: false")
    for lb in WALL_LABELS:
        if getattr(wm.per_wall, lb) is not None and lb not in scene.wall_labels:
            raise _fail(f"wall_material.per_wall.{lb}", _jsonable(getattr(wm.per_wall, lb)),
                        f"the scene has no wall {lb}: its walls are box.walls = "
                        f"{list(scene.box.walls)} and the compacting wall compact.wall = "
                        f"{scene.compact.wall!r}")


def _check_explicit(ex: Explicit, box: Box) -> None:
    """No particle pair overlapping, and no particle penetrating a wall, by more than
    overlap_tolerance * (smaller) radius. O(N log N) via a k-d tree."""
    # imported here: scipy.spatial adds to every job's start-up, and only scenes with
    # explicit particles need it
    from scipy.spatial import cKDTree
    pos, r, tol = ex.position, ex.radius, ex.overlap_tolerance
    pairs = cKDTree(pos).query_pairs(2 * r.max(), output_type="ndarray")
    if len(pairs):
        i, j = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))].T
        overlap = r[i] + r[j] - np.linalg.norm(pos[i] - pos[j], axis=1)
        allowed = tol * np.minimum(r[i], r[j])
        bad = np.flatnonzero(overlap > allowed)
        if bad.size:
            q = bad[0]
            raise _fail(
                f"particles.explicit.position[{i[q]}]", pos[i[q]],
                f"particles {i[q]} and {j[q]} overlap by {overlap[q]:.6g} m, more than "
                f"overlap_tolerance * smaller radius = {tol:g} * {min(r[i[q]], r[j[q]]):g} m = "
                f"{allowed[q]:.6g} m",
            )
    for wall in box.walls:
        a, plane = "xyz".index(wall[0]), box.bound(wall)
        gap = pos[:, a] - plane if wall.endswith("min") else plane - pos[:, a]
        depth = r - gap
        bad = np.flatnonzero(depth > tol * r)
        if bad.size:
            q = bad[0]
            raise _fail(
                f"particles.explicit.position[{q}]", pos[q],
                f"particle {q} (radius {r[q]:g} m) penetrates wall '{wall}' at {wall[0]} = "
                f"{plane} by {depth[q]:.6g} m, "
                f"more than overlap_tolerance * radius = {tol * r[q]:.6g} m",
            )


# ------------------------------------------------------------------- mappings


def _jsonable(value: Any) -> Any:
    if is_dataclass(value):
        return {f.name: _jsonable(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (tuple, list)):
        return [_jsonable(v) for v in value]
    return value
