# Numerical studies under results/studies/: error against run time of Gear-5 and Verlet, the
# stability suite, the sensitivity of the paper's table, the two engines and Janssen's
# columns. Settings: the config's `studies:` section (defaults in workflow/schemas/config.schema.yaml); what each
# reads and writes: granular.pipeline.registry and granular.pipeline.plan.


rule study_analytic:
    output:
        **outputs("study-analytic"),
    log:
        log_of("study-analytic"),
    benchmark:
        benchmark_of("study-analytic")
    params:
        **params("study-analytic"),
    script:
        "../scripts/study_analytic.py"


rule study_compaction:
    input:
        unpack(inputs("study-compaction")),
    output:
        **outputs("study-compaction"),
    log:
        log_of("study-compaction"),
    benchmark:
        benchmark_of("study-compaction")
    params:
        **params("study-compaction"),
    script:
        "../scripts/study_compaction.py"


rule study_error_vs_runtime:
    input:
        unpack(inputs("study-error-vs-runtime")),
    output:
        **outputs("study-error-vs-runtime"),
    log:
        log_of("study-error-vs-runtime"),
    benchmark:
        benchmark_of("study-error-vs-runtime")
    params:
        **params("study-error-vs-runtime"),
    script:
        "../scripts/study_error_vs_runtime.py"


rule study_sensitivity:
    input:
        unpack(inputs("study-sensitivity")),
    output:
        **outputs("study-sensitivity"),
    log:
        log_of("study-sensitivity"),
    benchmark:
        benchmark_of("study-sensitivity")
    params:
        **params("study-sensitivity"),
    script:
        "../scripts/study_sensitivity.py"


rule study_engines:
    input:
        unpack(inputs("study-engines")),
    output:
        **outputs("study-engines"),
    log:
        log_of("study-engines"),
    benchmark:
        benchmark_of("study-engines")
    params:
        **params("study-engines"),
    script:
        "../scripts/study_engines.py"


rule study_structure:
    input:
        unpack(inputs("study-structure")),
    output:
        **outputs("study-structure"),
    log:
        log_of("study-structure"),
    benchmark:
        benchmark_of("study-structure")
    params:
        **params("study-structure"),
    script:
        "../scripts/study_structure.py"


rule study_wall_share:
    input:
        unpack(inputs("study-wall-share")),
    output:
        **outputs("study-wall-share"),
    log:
        log_of("study-wall-share"),
    benchmark:
        benchmark_of("study-wall-share")
    params:
        **params("study-wall-share"),
    script:
        "../scripts/study_wall_share.py"


rule study_janssen_columns:
    output:
        **outputs("study-janssen-columns"),
    log:
        log_of("study-janssen-columns"),
    benchmark:
        benchmark_of("study-janssen-columns")
    params:
        **params("study-janssen-columns"),
    script:
        "../scripts/study_janssen_columns.py"


rule study_janssen:
    input:
        unpack(inputs("study-janssen")),
    output:
        **outputs("study-janssen"),
    log:
        log_of("study-janssen"),
    benchmark:
        benchmark_of("study-janssen")
    params:
        **params("study-janssen"),
    script:
        "../scripts/study_janssen.py"


rule study_stability_cases:
    output:
        **outputs("study-stability-cases"),
    log:
        log_of("study-stability-cases"),
    benchmark:
        benchmark_of("study-stability-cases")
    params:
        **params("study-stability-cases"),
    script:
        "../scripts/study_stability_cases.py"


rule study_deep_column:
    output:
        **outputs("study-deep-column"),
    log:
        log_of("study-deep-column"),
    benchmark:
        benchmark_of("study-deep-column")
    params:
        **params("study-deep-column"),
    script:
        "../scripts/study_deep_column.py"


rule study_stability:
    input:
        unpack(inputs("study-stability-table")),
    output:
        **outputs("study-stability-table"),
    log:
        log_of("study-stability-table"),
    benchmark:
        benchmark_of("study-stability-table")
    params:
        **params("study-stability-table"),
    script:
        "../scripts/study_stability.py"


rule study_box_fit:
    input:
        unpack(inputs("study-box-fit")),
    output:
        **outputs("study-box-fit"),
    log:
        log_of("study-box-fit"),
    benchmark:
        benchmark_of("study-box-fit")
    params:
        **params("study-box-fit"),
    script:
        "../scripts/study_box_fit.py"
