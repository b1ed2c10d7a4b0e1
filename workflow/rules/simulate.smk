# settle -> compact, one dataset each under results/{scene}/. A settle generates its particles
# (generate writes initial.nc only for a scene that lists `initial` in its outputs), or continues
# the settling of a scene that differs only in stopping earlier (granular.pipeline.plan).


rule generate:
    output:
        **outputs("generate"),
    log:
        log_of("generate"),
    benchmark:
        benchmark_of("generate")
    priority: priority_of("generate")
    threads: threads_of("generate")
    resources:
        **resources_of("generate"),
    params:
        **params("generate"),
    script:
        "../scripts/generate.py"


rule settle:
    input:
        unpack(inputs("settle")),
    output:
        **outputs("settle"),
    log:
        log_of("settle"),
    benchmark:
        benchmark_of("settle")
    priority: priority_of("settle")
    threads: threads_of("settle")
    resources:
        **resources_of("settle"),
    params:
        **params("settle"),
    script:
        "../scripts/settle.py"


rule compact:
    input:
        unpack(inputs("compact")),
    output:
        **outputs("compact"),
    log:
        log_of("compact"),
    benchmark:
        benchmark_of("compact")
    priority: priority_of("compact")
    threads: threads_of("compact")
    resources:
        **resources_of("compact"),
    params:
        **params("compact"),
    script:
        "../scripts/compact.py"


# A scene whose config entry has `import`: its settled state (and compaction) from another
# code's dumps, in place of settle (and compact); the other scenes never match these rules.
ruleorder: import_state > settle
ruleorder: import_series > compact


rule import_state:
    input:
        unpack(inputs("import-state")),
    output:
        **outputs("import-state"),
    log:
        log_of("import-state"),
    benchmark:
        benchmark_of("import-state")
    wildcard_constraints:
        scene=PLAN.import_pattern(),
    params:
        **params("import-state"),
    script:
        "../scripts/import_state.py"


rule import_series:
    input:
        unpack(inputs("import-series")),
    output:
        **outputs("import-series"),
    log:
        log_of("import-series"),
    benchmark:
        benchmark_of("import-series")
    wildcard_constraints:
        scene=PLAN.import_pattern(),
    params:
        **params("import-series"),
    script:
        "../scripts/import_series.py"
