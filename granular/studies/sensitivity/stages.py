"""The sensitivity study's file-to-file step, as the workflow runs it."""

import json

from ...analysis import field, tables
from ...io import datasets
from ...plots.studies import sensitivity as figure
from ..written import write_study
from .report import markdown
from .summary import sensitivity_dataset


def _kind(overrides):
    return "scene: " + "+".join(sorted(overrides)) if overrides else "scene"


def _describe(overrides, prefix=""):
    """``box.upper = [0.6, 0.7, None]; ...``: the leaves of a scene's overrides."""
    out = []
    for key, value in overrides.items():
        if isinstance(value, dict):
            out += _describe(value, f"{prefix}{key}.")
        else:
            out.append(f"{prefix}{key} = {value}")
    return out


def run_sensitivity(runs, variants, radii, seeds, spheres, field_spacing, out_nc, out_md,
                    out_png):
    """Write ``sensitivity.nc`` and from it ``sensitivity.md`` and ``sensitivity.png``.

    ``runs``: ``(variant, scene, seed, settled file, compaction file)`` of every run, the
    baseline's (variant ``"baseline"``: each scene's whole ensemble) among them; ``variants``:
    a scene variant's name -> its scene overrides; ``radii``: the representative-sphere radii
    (m) compared with ``spheres["radius"]`` on the baseline's first ``seeds`` runs of each
    scene; ``spheres``: the workflow's ``analysis.spheres`` (``state``, ``spacing``,
    ``radius``, m); ``field_spacing``: the field's grid spacing (m)."""
    values, info, parents, states = {}, {}, [], {}
    for v, scene, seed, settled, compaction in runs:
        s_ds = datasets.open_dataset(settled, "settle")
        c_ds = datasets.open_dataset(compaction, "compact")
        parents += [s_ds.attrs["dataset_id"], c_ds.attrs["dataset_id"]]
        state = datasets.state_from_dataset(s_ds if spheres["state"] == "settled" else c_ds)
        got = tables.quantities(c_ds)
        got.update(field.field_quantities(field.state_field(
            state, spheres["spacing"], spheres["radius"], field_spacing)))
        values[(v, scene, seed)] = got
        p = json.loads(s_ds.attrs["parameters"])
        info[(v, scene)] = {"threshold": p["settle"]["kinetic_energy_threshold"],
                            "energy": p["settle"]["energy"],
                            "friction": p["contact"]["friction"]}
        if v == "baseline":
            states.setdefault(scene, {})[seed] = state
    kinds = {v: (_kind(o), "; ".join(_describe(o)) or "none") for v, o in variants.items()}
    for r in radii:
        name = f"radius_{r:g}m"
        kinds[name] = ("spheres", f"representative spheres of radius {r:g} m "
                                  f"(baseline {spheres['radius']:g} m)")
        for scene, by_seed in states.items():
            for seed in list(by_seed)[:seeds]:
                values[(name, scene, seed)] = field.field_quantities(field.state_field(
                    by_seed[seed], spheres["spacing"], r, field_spacing))
            info[(name, scene)] = info[("baseline", scene)]
    scenes = list(states)
    ds = sensitivity_dataset(values, kinds, scenes, info)
    params = {"variants": variants, "radii": list(radii), "seeds": seeds,
              "spheres": dict(spheres), "field_spacing": field_spacing,
              "runs": [list(r[:3]) for r in runs]}
    return write_study(ds, "study-sensitivity", params, sorted(set(parents)),
                       "sensitivity of the table to the open inputs",
                       out_nc, out_md, markdown, out_png, figure)
