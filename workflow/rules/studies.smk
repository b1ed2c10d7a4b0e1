# Numerical studies (issue 5) under {RESULTS}/studies/: error against run time of Gear-5 and
# Verlet (analytic impacts, sliding, the paper's compaction at several time steps) and the
# stability suite (stiff and extreme scenes, dt: auto and a too-large dt). Include after
# common.smk (uses RESULTS, SCENES, table_scenes); `study_targets()` lists the final files.
#
# Settings: STUDIES below, deep-merged with a `studies:` config section when the config has
# one (the config schema must allow it). `compaction.scenes: null` takes this run's paper
# scenes (those with a `reference`); `deep_column.enabled: false` leaves the column out.

import copy as _copy

_STUDY_DEFAULTS = {
    "enabled": True,                                    # false: no study in this run
    "analytic": {"repeat": 3},
    "compaction": {"scenes": None, "duration": 0.2},   # s of compaction instead of 1 s
    "stability": {"duration": 0.5},                     # s of settling of each packing
    "deep_column": {"enabled": True, "count": 20000, "duration": 1.0},
}


def _study_settings(defaults, overrides):
    out = _copy.deepcopy(defaults)
    for key, value in (overrides or {}).items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _study_settings(out[key], value)
        else:
            out[key] = value
    return out


STUDIES = _study_settings(_STUDY_DEFAULTS, config.get("studies"))
STUDY_DIR = f"{RESULTS}/studies"
STUDY_SCENES = (STUDIES["compaction"]["scenes"] if STUDIES["compaction"]["scenes"] is not None
                else table_scenes())
for _name in STUDY_SCENES:
    if _name not in SCENES:
        raise ValueError(f"config key 'studies.compaction.scenes': {_name!r} is not a scene "
                         f"of this run; defined: {', '.join(SCENES) or 'none'}")


def study_compaction_cases():
    """Compaction-study case name -> scene key: compaction_mu{friction}."""
    return {f"compaction_mu{SCENES[n].contact.friction:g}": n for n in STUDY_SCENES}


def study_row_files(wildcards=None):
    out = [f"{STUDY_DIR}/analytic.nc"]
    if STUDY_SCENES:
        out.append(f"{STUDY_DIR}/compaction_dt.nc")
    return out


def study_stability_inputs(wildcards=None):
    out = [f"{STUDY_DIR}/stability_cases.nc"]
    if STUDIES["deep_column"]["enabled"]:
        out.append(f"{STUDY_DIR}/deep_column.nc")
    return out


def study_targets():
    """The studies' final files: add them to `rule all`."""
    if not STUDIES["enabled"]:
        return []
    return ([f"{STUDY_DIR}/error_vs_runtime.{e}" for e in ("nc", "png", "md")]
            + [f"{STUDY_DIR}/stability.{e}" for e in ("nc", "md")])


def study_dataset_targets():
    """Every netCDF file of the studies (for the catalog, if wanted)."""
    if not STUDIES["enabled"]:
        return []
    return study_row_files() + study_stability_inputs() + [
        f"{STUDY_DIR}/error_vs_runtime.nc", f"{STUDY_DIR}/stability.nc"]


rule study_analytic:
    output:
        f"{STUDY_DIR}/analytic.nc",
    params:
        repeat=STUDIES["analytic"]["repeat"],
    threads: 2  # reserves this 2-core machine (run times are measured; --cores caps it); kernels stay serial
    log:
        f"{STUDY_DIR}/logs/analytic.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/analytic.tsv"
    script:
        "../scripts/study_analytic.py"


rule study_compaction:
    input:
        [f"{RESULTS}/{n}/settled.nc" for n in study_compaction_cases().values()],
    output:
        f"{STUDY_DIR}/compaction_dt.nc",
    params:
        cases=list(study_compaction_cases()),
        scenes={c: parameters(SCENES[n], "compact") for c, n in study_compaction_cases().items()},
        names={c: SCENES[n].name for c, n in study_compaction_cases().items()},
        duration=STUDIES["compaction"]["duration"],
    threads: 2  # reserves this 2-core machine (run times are measured; --cores caps it); kernels stay serial
    log:
        f"{STUDY_DIR}/logs/compaction.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/compaction.tsv"
    script:
        "../scripts/study_compaction.py"


rule study_error_vs_runtime:
    input:
        study_row_files(),
    output:
        nc=f"{STUDY_DIR}/error_vs_runtime.nc",
        png=report(f"{STUDY_DIR}/error_vs_runtime.png",
                   caption="../report/study_error_vs_runtime.rst", category="studies"),
        md=f"{STUDY_DIR}/error_vs_runtime.md",
    log:
        f"{STUDY_DIR}/logs/error_vs_runtime.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/error_vs_runtime.tsv"
    script:
        "../scripts/study_error_vs_runtime.py"


rule study_stability_cases:
    output:
        f"{STUDY_DIR}/stability_cases.nc",
    params:
        duration=STUDIES["stability"]["duration"],
    log:
        f"{STUDY_DIR}/logs/stability_cases.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/stability_cases.tsv"
    script:
        "../scripts/study_stability_cases.py"


rule study_deep_column:
    output:
        f"{STUDY_DIR}/deep_column.nc",
    params:
        n_particles=STUDIES["deep_column"]["count"],
        duration=STUDIES["deep_column"]["duration"],
    log:
        f"{STUDY_DIR}/logs/deep_column.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/deep_column.tsv"
    script:
        "../scripts/study_deep_column.py"


rule study_stability:
    input:
        study_stability_inputs(),
    output:
        nc=f"{STUDY_DIR}/stability.nc",
        md=report(f"{STUDY_DIR}/stability.md", caption="../report/study_stability.rst",
                  category="studies"),
    log:
        f"{STUDY_DIR}/logs/stability.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/stability.tsv"
    script:
        "../scripts/study_stability.py"
