# ParaView files, the sweep summaries, the paper's table and the catalog of datasets.


rule vtp:
    input:
        unpack(inputs("vtp")),
    output:
        **outputs("vtp"),
    log:
        log_of("vtp"),
    benchmark:
        benchmark_of("vtp")
    resources:
        **resources_of("vtp"),
    params:
        **params("vtp"),
    script:
        "../scripts/vtp.py"


rule sweep_summary:
    input:
        unpack(inputs("sweep-summary")),
    output:
        **outputs("sweep-summary"),
    log:
        log_of("sweep-summary"),
    benchmark:
        benchmark_of("sweep-summary")
    params:
        **params("sweep-summary"),
    script:
        "../scripts/sweep_summary.py"


rule paper_reference:
    input:
        "workflow/data/paper_values.yaml",
    output:
        **outputs("paper-reference"),
    log:
        log_of("paper-reference"),
    params:
        **params("paper-reference"),
    script:
        "../scripts/paper_reference.py"


rule stress_table:
    input:
        unpack(inputs("stress-table")),
    output:
        **outputs("stress-table"),
    log:
        log_of("stress-table"),
    params:
        **params("stress-table"),
    script:
        "../scripts/stress_table.py"


rule catalog:
    input:
        unpack(inputs("catalog")),
    output:
        **outputs("catalog"),
    log:
        log_of("catalog"),
    params:
        **params("catalog"),
    script:
        "../scripts/catalog.py"
