# Config validation and target functions: rule files carry no other Python logic.
from snakemake.utils import validate

from granular.scene import Scene
from granular.stages import parameters

validate(config, "../schemas/config.schema.yaml")

RESULTS = config["results"]
ANALYSIS = config["analysis"]


def scene(name):
    """The validated scene `name`: config's `base` scene updated with the scene's overrides."""
    if name not in config["scenes"]:
        raise ValueError(f"config key 'scenes': no scene named {name!r}; "
                         f"defined: {', '.join(config['scenes'])}")
    base = Scene.from_mapping({**config.get("base", {}), "name": name})
    return base.updated(config["scenes"][name] or {})


# validate every scene before anything runs, so a bad value stops the workflow at once
SCENES = {name: scene(name) for name in config["scenes"]}


def stage_params(stage):
    """`params:` of a stage: exactly the scene sections that stage depends on."""
    return lambda wildcards: parameters(SCENES[wildcards.scene], stage)


for name in config["run"]:
    if name not in SCENES:
        raise ValueError(f"config key 'run': {name!r} is not a scene; defined: {', '.join(SCENES)}")


def all_targets():
    return [f"{RESULTS}/{name}/{f}.nc" for name in config["run"]
            for f in ("compaction", "field")]
