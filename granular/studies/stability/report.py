"""The suite's records as a dataset over ``case``, and its table (Markdown) from that dataset
only."""

import math

import numpy as np
import xarray as xr

from ...io.variables import STABILITY_FIELDS, variable
from .cases import ESCALATE, FACTOR


def suite_dataset(records, factor=FACTOR):
    """The suite's records over a ``case`` dimension."""
    data = {}
    for k in STABILITY_FIELDS:
        values = [r.get(k, "" if isinstance(records[0].get(k), str) else math.nan)
                  for r in records]
        is_str = any(isinstance(v, str) for v in values)
        arr = (np.array([str(v) for v in values], dtype=object) if is_str
               else np.array(values, float))
        data[k] = variable(k, arr, dataset="stability")
    ds = xr.Dataset(data, coords={"case": np.array([r["case"] for r in records], dtype=object)})
    ds.attrs["too_large_factor"] = factor
    return ds


def _g(x, fmt=".3g"):
    try:
        return "-" if not np.isfinite(x) else format(x, fmt)
    except TypeError:
        return str(x)


def markdown(ds):
    """The suite's table (Markdown) from its dataset: every case with its outcome."""
    factor = ds.attrs.get("too_large_factor", FACTOR)
    lines = [
        "# Stability suite",
        "",
        f"Each scene runs with `dt: auto` (guard on), then with an explicit dt of {factor:g} x "
        f"its stability bound: refused as a scene value (TimeStepError), and forced past the "
        f"check through the stage runner (no output on a guard stop; last good state kept), "
        f"at {', '.join(f'{x:g}' for x in ESCALATE)} x the bound in turn until the guard "
        f"stops it (the bound is conservative where friction or stiffness make the overlaps "
        f"small: the tangential stiffness is taken at the guard's largest overlap). "
        f"Overlaps are fractions of the smaller radius; energy growth is the largest rise of "
        f"B = kinetic + elastic + gravitational potential - work of the moving walls above "
        f"its initial value, over the largest kinetic + elastic energy (no source can raise "
        f"B); 'final' is B's final change on the same scale (negative: dissipated).",
        "",
        "| case | N | dt auto (s) | bound (s) | dt: auto outcome | max overlap | expected | "
        "energy growth | final | too-large dt refused (names bound) | forced run (x bound) | "
        "stopped at (s) | output | last good state |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for k, name in enumerate(ds["case"].values.astype(str)):
        v = {f: ds[f].values[k] for f in STABILITY_FIELDS}
        refused = ("yes" if v["refused"] == 1 else "no") + (" (yes)" if v["names_bound"] == 1
                                                            else " (no)")
        forced = (f"{_g(v['forced_factor'])} x: stopped, {v['forced_guard']}"
                  if v["forced_stopped"] == 1 else f"{_g(v['forced_factor'])} x: ran to the end")
        if v["forced_stable_factors"]:
            forced += f" ({v['forced_stable_factors']} x: ran to the end)"
        output = ("none written" if v["output_written"] == 0 else
                  ("written, finite" if v["output_finite"] == 1 else "written, NON-FINITE"))
        good = ("kept, finite" if v["lastgood_finite"] == 1 else
                ("kept, NON-FINITE" if v["lastgood_written"] == 1 else "-"))
        lines.append(
            f"| {name} | {_g(v['n_particles'], '.0f')} | {_g(v['dt_auto'])} | {_g(v['dt_bound'])} "
            f"| {v['auto_outcome']} | {_g(v['max_overlap'])} | {_g(v['expected_overlap'])} "
            f"| {_g(v['energy_growth'], '.2e')} | {_g(v['energy_change'], '.2e')} | {refused} "
            f"| {forced} | {_g(v['forced_time'], '.4g')} | {output} | {good} |")
    lines += ["", "## Scenes", ""]
    lines += [f"- {n}: {d}" for n, d in zip(ds["case"].values.astype(str),
                                             ds["description"].values.astype(str))]
    msgs = [(n, m) for n, m in zip(ds["case"].values.astype(str),
                                   ds["auto_message"].values.astype(str)) if m]
    if msgs:
        lines += ["", "## Guard messages of dt: auto runs", ""]
        lines += [f"- {n}: {m}" for n, m in msgs]
    examples = [(n, m) for n, m in zip(ds["case"].values.astype(str),
                                       ds["forced_message"].values.astype(str)) if m][:3]
    if examples:
        lines += ["", "## Examples of the forced runs' messages", ""]
        lines += [f"- {n}: {m}" for n, m in examples]
    refusal = [m for m in ds["refusal_message"].values.astype(str) if m][:1]
    if refusal:
        lines += ["", "## Example of a refusal", "", f"- {refusal[0]}"]
    return "\n".join(lines) + "\n"
