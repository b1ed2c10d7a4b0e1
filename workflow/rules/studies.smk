# Numerical studies under {RESULTS}/studies/: error against run time of Gear-5 and Verlet
# (analytic impacts, sliding, the paper's compaction at several time steps, beside the
# ensembles' spread), the stability suite (stiff and extreme scenes, dt: auto and a too-large
# dt) and the sensitivity of the paper's table to what the paper leaves open (its variants'
# simulations are ordinary scenes: simulate.smk). Settings: the config's
# `studies:` section (defaults in workflow/schemas/config.schema.yaml); the targets and
# lookups are in common.smk.


rule study_analytic:
    output:
        f"{STUDY_DIR}/analytic.nc",
    log:
        f"{STUDY_DIR}/logs/analytic.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/analytic.tsv"
    params:
        code=code_of("study-analytic"),
        repeat=STUDIES["analytic"]["repeat"],
    script:
        "../scripts/study_analytic.py"


rule study_compaction:
    input:
        study_compaction_settled,
    output:
        f"{STUDY_DIR}/compaction_dt.nc",
    log:
        f"{STUDY_DIR}/logs/compaction.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/compaction.tsv"
    params:
        code=code_of("study-compaction"),
        cases=STUDY_COMPACTION["cases"],
        scenes=STUDY_COMPACTION["scenes"],
        names=STUDY_COMPACTION["names"],
        duration=STUDIES["compaction"]["duration"],
    script:
        "../scripts/study_compaction.py"


rule study_error_vs_runtime:
    input:
        **study_error_inputs(),
    output:
        nc=f"{STUDY_DIR}/error_vs_runtime.nc",
        png=report(
            f"{STUDY_DIR}/error_vs_runtime.png",
            caption="../report/study_error_vs_runtime.rst",
            category="studies",
        ),
        md=f"{STUDY_DIR}/error_vs_runtime.md",
    log:
        f"{STUDY_DIR}/logs/error_vs_runtime.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/error_vs_runtime.tsv"
    params:
        code=code_of("study-error-vs-runtime"),
        ensembles=study_error_ensembles(),
    script:
        "../scripts/study_error_vs_runtime.py"


rule study_sensitivity:
    input:
        settled=sensitivity_files("settled"),
        compaction=sensitivity_files("compaction"),
    output:
        nc=f"{STUDY_DIR}/sensitivity.nc",
        md=f"{STUDY_DIR}/sensitivity.md",
        png=report(
            f"{STUDY_DIR}/sensitivity.png",
            caption="../report/study_sensitivity.rst",
            category="studies",
        ),
    log:
        f"{STUDY_DIR}/logs/sensitivity.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/sensitivity.tsv"
    params:
        code=code_of("study-sensitivity"),
        runs=sensitivity_runs() if SENSITIVITY else [],
        variants=SENSITIVITY.variants if SENSITIVITY else {},
        radii=SENSITIVITY.radii if SENSITIVITY else [],
        seeds=SENSITIVITY.seeds if SENSITIVITY else 0,
        spheres=ANALYSIS["spheres"],
        field=ANALYSIS["field"],
    script:
        "../scripts/study_sensitivity.py"


rule study_janssen_columns:
    output:
        f"{STUDY_DIR}/janssen/mu{{wall_friction}}.nc",
    log:
        f"{STUDY_DIR}/logs/janssen_mu{{wall_friction}}.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/janssen_mu{{wall_friction}}.tsv"
    params:
        code=code_of("study-janssen-columns"),
        side=JANSSEN["side"],
        heights=JANSSEN["heights"],
        particle_friction=JANSSEN["particle_friction"],
        seed=JANSSEN["seed"],
        max_time=JANSSEN["max_time"],
    script:
        "../scripts/study_janssen_columns.py"


rule study_janssen:
    input:
        janssen_columns(),
    output:
        nc=f"{STUDY_DIR}/janssen.nc",
        md=report(
            f"{STUDY_DIR}/janssen.md",
            caption="../report/study_janssen.rst",
            category="studies",
        ),
        png=report(
            f"{STUDY_DIR}/janssen.png",
            caption="../report/study_janssen.rst",
            category="studies",
        ),
    log:
        f"{STUDY_DIR}/logs/janssen.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/janssen.tsv"
    params:
        code=code_of("study-janssen"),
    script:
        "../scripts/study_janssen.py"


rule study_stability_cases:
    output:
        f"{STUDY_DIR}/stability_cases.nc",
    log:
        f"{STUDY_DIR}/logs/stability_cases.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/stability_cases.tsv"
    params:
        code=code_of("study-stability-cases"),
        duration=STUDIES["stability"]["duration"],
    script:
        "../scripts/study_stability_cases.py"


rule study_deep_column:
    output:
        f"{STUDY_DIR}/deep_column.nc",
    log:
        f"{STUDY_DIR}/logs/deep_column.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/deep_column.tsv"
    params:
        code=code_of("study-deep-column"),
        n_particles=STUDIES["deep_column"]["count"],
        duration=STUDIES["deep_column"]["duration"],
    script:
        "../scripts/study_deep_column.py"


rule study_stability:
    input:
        study_stability_inputs(),
    output:
        nc=f"{STUDY_DIR}/stability.nc",
        md=report(
            f"{STUDY_DIR}/stability.md",
            caption="../report/study_stability.rst",
            category="studies",
        ),
    log:
        f"{STUDY_DIR}/logs/stability.log",
    benchmark:
        f"{STUDY_DIR}/benchmarks/stability.tsv"
    params:
        code=code_of("study-stability-table"),
    script:
        "../scripts/study_stability.py"
