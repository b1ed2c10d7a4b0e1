"""Why the paper's values fall outside the table's ensembles: the section "Reading" of the
table's Markdown, written from ``tables/stress_ensemble.nc`` and the studies' datasets only.

Every quantity whose paper value lies outside its scene's ensemble range is read, scene by
scene, against the studies built for it, each through its dataset's variables:

- the box fit (``studies/box_fit.nc``): the observables it fits (``scene:quantity``), the
  model at the fitted box against the paper, and whether its evidence is clear;
- the structure (``studies/structure.nc``): the two modes of sigma_11 (``mode``), the Eq. 1
  normal stresses per mode and the paper's value against the nearer mode;
- the wall share (``studies/wall_share.nc``): the lateral walls' share of the weight under
  each tangential law and its paired difference from this project's law.

What no study explains is set against chance: a new draw from the distribution of n
exchangeable members falls outside their range with probability 2/(n + 1). A bimodal
ensemble's mean and standard deviation describe neither mode, so the section ends with the
medians and quartiles of the Eq. 1 normal stresses.

Units: the datasets SI; the text in the table's display units
(:data:`granular.analysis.quantities.QUANTITIES`); chances 1.
"""

import numpy as np

from .modes import DRAWS, gap_p_value, split
from .tables import QUANTITY, display, statistics

STUDIES = {"box_fit": "box fit", "structure": "structure", "wall_share": "wall share"}
"""The studies the reading takes (their config keys ``studies.<name>``) -> their names in the
text."""

SHARE = ("lateral_weight_fraction",)
"""The quantities the wall-share study was built for."""

STRUCTURE_STRESSES = ("eq1_xx", "eq1_yy", "eq1_zz")
"""The table's stresses the structure study holds per member."""

NEEDS = {
    "box_fit": ("observable", "prediction", "prediction_se", "residual", "fitted_area",
                "fitted_area_se", "fitted_aspect", "fitted_aspect_se", "today_area",
                "today_aspect", "clear", "verdict_reasons"),
    "structure": ("mode",) + STRUCTURE_STRESSES,
    "wall_share": ("tangential", "quantity", "difference", "difference_se") + SHARE,
}
"""Study -> the variables of its dataset the reading uses."""

NEEDS_ATTRS = {"wall_share": ("significant",)}
"""Study -> the attributes of its dataset the reading uses."""

MODE_STRESSES = ("eq1_xx", "eq1_yy")
"""The stresses whose modes the structure study compares (sigma_11 and sigma_22)."""

ROBUST = ("eq1_xx", "eq1_yy", "eq1_zz")
"""The quantities whose medians and quartiles the section gives."""

CONSISTENT = 2.0
"""A model (or a mode) whose mean lies within this many of its spreads of the paper's value
is consistent with it."""

SAME = 0.01
"""Two quantities whose members differ by less than this fraction of their spread count as
one comparison (:func:`same_members`)."""

UNLIKELY = 0.05
"""A gap between two groups whose chance under one Gaussian is below this makes two modes."""


class ReadingError(ValueError):
    """A study's dataset that lacks what the reading needs; the message names the file, the
    variable and what the reading needs."""


def check(name, ds):
    """Raise :class:`ReadingError` unless the dataset ``ds`` of study ``name`` (a key of
    :data:`STUDIES`) has the variables :data:`NEEDS` and attributes :data:`NEEDS_ATTRS`."""
    if name not in STUDIES:
        raise ReadingError(f"no study {name!r} in the reading: the studies are "
                           f"{', '.join(STUDIES)}")
    source = ds.encoding.get("source", f"the {STUDIES[name]} dataset")
    for kind, names, held in (("variable", NEEDS[name], ds.variables),
                              ("attribute", NEEDS_ATTRS.get(name, ()), ds.attrs)):
        missing = [v for v in names if v not in held]
        if missing:
            raise ReadingError(
                f"{source}: no {kind} {missing[0]!r} in the {STUDIES[name]} study's dataset "
                f"(written by an older run? rerun that study); the reading needs the "
                f"{kind}s {', '.join(names)}")


def chance_outside(n):
    """The chance (1) that a new draw from the distribution of ``n`` exchangeable values
    falls outside their range: 2/(n + 1)."""
    return 2.0 / (n + 1)


def expected_outside(counts):
    """How many of the comparisons (``counts``: each one's number of members) are expected
    outside their ensemble's range by chance alone: the sum of :func:`chance_outside`."""
    return float(sum(chance_outside(n) for n in counts))


def quartiles(values):
    """``(first quartile, median, third quartile)`` of the finite ``values`` (linear
    interpolation between the ordered values, numpy's default); NaNs without values."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if not len(v):
        return (np.nan,) * 3
    return tuple(float(x) for x in np.percentile(v, [25, 50, 75]))


def _with_unit(x, q):
    return f"{display(x, q)} {q.unit}".rstrip()


def _scalar(ds, name):
    return ds[name].values.item()


# -- each study's reading of one quantity: (text, "explains" | "consistent" | "no") or None

def _box_fit(ds, scene, name, paper):
    obs = f"{scene}:{name}"
    if obs not in ds["observable"].values.astype(str):
        return None
    q = QUANTITY[name]
    at = ds.sel(observable=obs)
    model = float(at["prediction"].sel(at="fitted"))
    se = float(at["prediction_se"].sel(at="fitted"))
    r, r0 = float(at["residual"].sel(at="fitted")), float(at["residual"].sel(at="today"))
    near = abs(r) <= CONSISTENT
    text = (f"box fit: at the fitted box {display(model, q)} ± {_with_unit(se, q)}, "
            f"(model − paper)/s = {r:+.1f} (today's box {r0:+.1f}), "
            + ("consistent" if near else "not consistent") + " with the paper")
    clear = bool(_scalar(ds, "clear"))
    return text, ("explains" if clear else "consistent") if near else "no"


def _nearer_mode(values, mode, paper):
    """The mode (0 or 1) whose mean lies nearer ``paper`` and the paper's z-score in that
    mode's spread (sample standard deviation; NaN for one member)."""
    means = [np.nanmean(values[mode == m]) for m in (0, 1)]
    m = int(np.argmin([abs(paper - x) for x in means]))
    own = values[(mode == m) & np.isfinite(values)]
    std = own.std(ddof=1) if len(own) > 1 else np.nan
    return m, (paper - means[m]) / std if std > 0 else np.nan


def _structure(ds, scene, name, paper, draws):
    if name not in STRUCTURE_STRESSES or scene not in ds["scene"].values:
        return None
    mode = ds["mode"].sel(scene=scene).values
    counts = [int((mode == m).sum()) for m in (0, 1)]
    parts, chances = [], {}
    for s in dict.fromkeys((name,) + MODE_STRESSES):
        v = ds[s].sel(scene=scene).values
        q = QUANTITY[s]
        chances[s] = gap_p_value(split(v)[1], int(np.isfinite(v).sum()), draws)
        chance = f"< {1 / draws:.0g}" if chances[s] == 0 else f"{chances[s]:.2g}"
        parts.append(f"{q.symbol} {display(np.nanmean(v[mode == 0]), q)} and "
                     f"{_with_unit(np.nanmean(v[mode == 1]), q)} (gap's chance {chance})")
    values = ds[name].sel(scene=scene).values
    m, z = _nearer_mode(values, mode, paper)
    near = np.isfinite(z) and abs(z) <= CONSISTENT
    text = (f"structure: the modes of σ11 ({counts[0]} members less compressive, "
            f"{counts[1]} more) have mean " + "; ".join(parts)
            + f"; the paper's value lies nearer the {('less', 'more')[m]} compressive mode, "
            f"z = {z:+.1f} in its spread")
    return text, "explains" if near and chances[name] < UNLIKELY else "no"


def _wall_share(ds, scene, name, paper):
    if name not in SHARE or scene not in ds["scene"].values:
        return None
    q = QUANTITY[name]
    laws = ds["tangential"].values.astype(str)
    k = list(ds["quantity"].values.astype(str)).index(name)
    d = ds["difference"].sel(scene=scene).values[:, k]
    se = ds["difference_se"].sel(scene=scene).values[:, k]
    v = ds[name].sel(scene=scene).values                 # (tangential, seed)
    means = np.nanmean(v, axis=1)
    own = ~np.isfinite(d)                                # this project's law: no difference
    significant = float(ds.attrs["significant"])
    toward = np.sign(paper - means[own][0]) if own.any() else 0.0
    inside = [law for law, row in zip(laws, v) if np.nanmin(row) <= paper <= np.nanmax(row)]
    moved = [law for law, di, si in zip(laws, d, se)
             if np.isfinite(di) and abs(di) > significant * si and np.sign(di) == toward]
    lo, hi = int(np.nanargmin(means)), int(np.nanargmax(means))
    beyond = f"beyond {significant:g} standard errors toward the paper"
    text = (f"wall share: the tangential laws' mean shares run from {display(means[lo], q)} "
            f"({laws[lo]}) to {_with_unit(means[hi], q)} ({laws[hi]})"
            + (f", this project's law {_with_unit(means[own][0], q)}" if own.any() else "")
            + f"; their paired differences from it {np.nanmin(d):+.2f} to "
            f"{np.nanmax(d):+.2f} σ, " + (f"{beyond}: {', '.join(moved)}" if moved else
                                           f"none {beyond}")
            + "; the paper's value lies inside the members' range of "
            + (", ".join(inside) if inside else "no law"))
    return text, "explains" if set(moved) & set(inside) else "no"


_READERS = {"box_fit": _box_fit, "structure": _structure, "wall_share": _wall_share}


def same_members(a, b, tolerance=SAME):
    """Whether two quantities' member values ``a`` and ``b`` agree member by member within
    ``tolerance`` of their spread (sample standard deviation; exactly where it is zero), as
    sigma_ij and sigma_ji of Eq. 1 do: then they are one comparison, not two."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or not np.array_equal(np.isfinite(a), np.isfinite(b)):
        return False
    ok = np.isfinite(a)
    if not ok.any():
        return True
    spread = np.std(a[ok], ddof=1) if ok.sum() > 1 else 0.0
    return bool(np.abs(a[ok] - b[ok]).max() <= tolerance * spread)


def _transposed(name):
    """``eq1_ba`` for a tensor component ``eq1_ab``; None for any other quantity."""
    head, _, axes = name.rpartition("_")
    return f"{head}_{axes[::-1]}" if head == "eq1" and len(axes) == 2 else None


def _groups(rows, ensemble, scene):
    """The rows of one scene's table, sigma_ij and sigma_ji together where their members
    agree (:func:`same_members`)."""
    groups = []
    for _, r in rows.iterrows():
        v = ensemble[r["quantity"]].sel(scene=scene).values
        for g in groups:
            if _transposed(g[0]["quantity"]) == r["quantity"] and same_members(
                    ensemble[g[0]["quantity"]].sel(scene=scene).values, v):
                g.append(r)
                break
        else:
            groups.append([r])
    return groups


def _bullet(group, scene, studies, draws):
    """A bullet of the quantities ``group`` (table rows outside their range, with the same
    members), what each study that addresses them says and the conclusion; and whether a
    study explains them or is consistent with them."""
    r = group[0]
    q = QUANTITY[r["quantity"]]
    papers = list(dict.fromkeys(display(g["paper"], q) for g in group))
    side = "above" if r["paper"] > r["max"] else "below"
    clauses, verdicts = [], []
    for name, reader in _READERS.items():
        ds = studies.get(name)
        if ds is None:
            continue
        extra = (draws,) if name == "structure" else ()
        read = reader(ds, scene, r["quantity"], r["paper"], *extra)
        if read is not None:
            clauses.append(read[0])
            verdicts.append((read[1], STUDIES[name]))
    explains = [s for v, s in verdicts if v == "explains"]
    consistent = [s for v, s in verdicts if v == "consistent"]
    if explains:
        end = f"explained by the {' and the '.join(explains)}."
    elif consistent:
        end = (f"consistent with the {' and the '.join(consistent)}, but not settled (its "
               "evidence is not clear).")
    else:
        end = "none of the studies explains it."
    head = (f"- **{' and '.join(g['symbol'] for g in group)}**: paper "
            f"{' and '.join(papers)} {q.unit}".rstrip()
            + f", {side} every member's ({display(r['min'], q)} – {_with_unit(r['max'], q)})")
    return head + "".join(f"; {c}" for c in clauses) + f". → {end}", bool(explains or consistent)


def _box_fit_line(ds):
    a0, a, se = (float(ds[k]) for k in ("today_area", "fitted_area", "fitted_area_se"))
    r0, r, rse = (float(ds[k]) for k in ("today_aspect", "fitted_aspect", "fitted_aspect_se"))
    reason = str(_scalar(ds, "verdict_reasons"))
    return (f"The box fit's fitted box: area {a:.4f} ± {se:.4f} m² (today's {a0:.4f} m²), "
            f"aspect Lx/Ly {r:.2f} ± {rse:.2f} (today's {r0:.2f}); its evidence is "
            + ("clear." if bool(_scalar(ds, "clear")) else f"not clear: {reason}."))


def _chance(counted, outside, read):
    """The paragraph on chance: ``counted`` the members of each comparison, ``outside`` how
    many lie outside and ``read`` how many of those a study explains or is consistent with;
    each a pair (every comparison, the independent ones)."""
    (ns, ns1), (k, k1) = counted, outside
    if not ns:
        return "No quantity has a paper value to compare."
    per_n = ", ".join(f"{chance_outside(n):.0%} for n = {n}" for n in sorted(set(ns)))
    text = (f"For n exchangeable seeds a new draw from the same distribution falls outside "
            f"their range with probability 2/(n + 1) ({per_n}). Of the {len(ns)} quantities "
            f"compared, {k} lie outside, against {expected_outside(ns):.1f} expected by chance "
            f"alone; a study explains or is consistent with {read} of them, none with the "
            f"other {k - read}.")
    if len(ns1) < len(ns):
        text += (f" Counting once the quantities whose members agree (σij and σji of the "
                 f"symmetric tensor): {k1} of {len(ns1)} outside, against "
                 f"{expected_outside(ns1):.1f} expected.")
    return text


def _robust(ensemble):
    lines = ["| scene | quantity | unit | median | quartiles | paper |",
             "| --- | --- | --- | --- | --- | --- |"]
    for scene in ensemble["scene"].values.astype(str):
        for name in ROBUST:
            q = QUANTITY[name]
            lo, mid, hi = quartiles(ensemble[name].sel(scene=scene).values)
            paper = float(ensemble[f"paper_{name}"].sel(scene=scene))
            lines.append(f"| {scene} | {q.symbol} | {q.unit or '1'} | {display(mid, q)} | "
                         f"{display(lo, q)} – {display(hi, q)} | {display(paper, q)} |")
    return lines


def markdown(ensemble, studies, draws=DRAWS):
    """The section "## Reading" of the table's Markdown (a string): from ``ensemble``
    (``tables/stress_ensemble.nc``) and ``studies``, study name (:data:`STUDIES`) -> its
    dataset, or None (or absent) where the run does not make it. Per scene, a bullet for
    each quantity outside its ensemble's range (sigma_ij and sigma_ji together where their
    members agree) with what each study that addresses it says; how many are outside
    against chance; the medians and quartiles of :data:`ROBUST`. ``draws``: Monte Carlo
    samples of a gap's chance (:func:`granular.analysis.modes.gap_p_value`). A study's
    dataset without a variable the reading needs raises :class:`ReadingError`."""
    for name, ds in studies.items():
        if ds is not None:
            check(name, ds)
    studies = {k: studies.get(k) for k in STUDIES}
    table = statistics(ensemble)
    compared = table[table["inside"].notna()]
    off = [STUDIES[k] for k, ds in studies.items() if ds is None]
    lines = ["## Reading", "",
             "Each quantity outside its ensemble's range, scene by scene, and what the studies "
             "(results/studies/) say of it: s is one packing's spread with the model's error, "
             "z a distance in standard deviations, a gap's chance that of as many values "
             "drawn from one Gaussian splitting as far apart.", ""]
    if off:
        lines += ["Studies not run (off in the config: studies.enabled, "
                  "studies.<name>.enabled): " + ", ".join(off) + ".", ""]
    if studies["box_fit"] is not None:
        lines += [_box_fit_line(studies["box_fit"]), ""]
    counted, outside, read = ([], []), [0, 0], 0
    for scene, rows in compared.groupby("scene", sort=False):
        lines += [f"### {scene}", ""]
        bullets = 0
        for group in _groups(rows, ensemble, scene):
            out = [r for r in group if not bool(r["inside"])]   # every row compared
            counted[0].extend(int(r["n"]) for r in group)
            counted[1].append(int(group[0]["n"]))
            outside[0] += len(out)
            outside[1] += bool(out)
            if out:
                text, ok = _bullet(out, scene, studies, draws)
                lines.append(text)
                read += ok * len(out)
                bullets += 1
        if not bullets:
            lines.append("Every paper value lies inside the ensemble's range.")
        lines.append("")
    lines += ["### Chance", "", _chance(counted, outside, read), "",
              "### Medians and quartiles", "",
              "A bimodal ensemble's mean ± standard deviation describes neither mode; its "
              "median and quartiles (linear between the ordered members) show where the "
              "members lie.", ""] + _robust(ensemble)
    return "\n".join(lines) + "\n"
