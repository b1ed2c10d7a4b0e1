# generate -> settle -> compact, one dataset each under results/{scene}/.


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
