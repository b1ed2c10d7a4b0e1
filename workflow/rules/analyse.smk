# spheres -> field: the stress inside the packing (paper, section 3.3).


rule spheres:
    input:
        unpack(inputs("spheres")),
    output:
        **outputs("spheres"),
    log:
        log_of("spheres"),
    benchmark:
        benchmark_of("spheres")
    resources:
        **resources_of("spheres"),
    params:
        **params("spheres"),
    script:
        "../scripts/spheres.py"


rule field:
    input:
        unpack(inputs("field")),
    output:
        **outputs("field"),
    log:
        log_of("field"),
    benchmark:
        benchmark_of("field")
    resources:
        **resources_of("field"),
    params:
        **params("field"),
    script:
        "../scripts/field.py"


rule structure:
    input:
        unpack(inputs("structure")),
    output:
        **outputs("structure"),
    log:
        log_of("structure"),
    benchmark:
        benchmark_of("structure")
    resources:
        **resources_of("structure"),
    params:
        **params("structure"),
    script:
        "../scripts/structure.py"
