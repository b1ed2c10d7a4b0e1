# The paper's figures of each scene (results/{scene}/figures/), one rule driven by the table
# workflow/data/figures.yaml, and the sweep figures.


rule figure:
    input:
        unpack(inputs("figure")),
    output:
        **outputs("figure"),
    log:
        log_of("figure"),
    benchmark:
        benchmark_of("figure")
    resources:
        **resources_of("figure"),
    params:
        **params("figure"),
    script:
        "../scripts/figure.py"


rule sweep_figures:
    input:
        unpack(inputs("sweep-figures")),
    output:
        **outputs("sweep-figures"),
    log:
        log_of("sweep-figures"),
    benchmark:
        benchmark_of("sweep-figures")
    params:
        **params("sweep-figures"),
    script:
        "../scripts/sweep_figures.py"
