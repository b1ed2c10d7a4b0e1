# The paper's figures of each scene (results/{scene}/figures/), one rule driven by the table
# workflow/data/figures.yaml, and the sweep figures.


rule figure:
    input:
        figure_input,
    output:
        report(
            f"{RESULTS}/{{scene}}/figures/{{figure}}.png",
            caption="../report/figure.rst",
            category="{scene}",
        ),
    log:
        f"{RESULTS}/{{scene}}/logs/{{figure}}.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/{{figure}}.tsv"
    resources:
        mem_mb=job_resource("figures", "mem_mb"),
        runtime=job_resource("figures", "runtime"),
    params:
        code=figure_code_of,
        function=figure_entry("function"),
        caption=figure_entry("caption"),
    script:
        "../scripts/figure.py"


rule sweep_figures:
    input:
        f"{RESULTS}/sweeps/{{sweep}}/summary.nc",
    output:
        report(
            expand(f"{RESULTS}/sweeps/{{{{sweep}}}}/{{f}}.png", f=SWEEP_FIGURES),
            caption="../report/sweep.rst",
            category="sweep {sweep}",
        ),
    log:
        f"{RESULTS}/sweeps/{{sweep}}/logs/figures.log",
    benchmark:
        f"{RESULTS}/sweeps/{{sweep}}/benchmarks/figures.tsv"
    params:
        code=code_of("sweep-figures"),
    script:
        "../scripts/sweep_figures.py"
