# The paper's figures per scene (results/{scene}/figures/) and the sweep figures.


rule fig_settling:
    input:
        f"{RESULTS}/{{scene}}/settled.nc",
    output:
        report(f"{RESULTS}/{{scene}}/figures/fig2_settling.png",
               caption="../report/fig2.rst", category="{scene}"),
    resources:
        mem_mb=job_resource("figures", "mem_mb"),
        runtime=job_resource("figures", "runtime"),
    log:
        f"{RESULTS}/{{scene}}/logs/fig2.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/fig2.tsv"
    params:
        figure="settling_snapshot",
    script:
        "../scripts/figure.py"


rule fig_assembly:
    input:
        f"{RESULTS}/{{scene}}/settled.nc",
    output:
        report(f"{RESULTS}/{{scene}}/figures/fig3-6_assembly.png",
               caption="../report/fig3.rst", category="{scene}"),
    resources:
        mem_mb=job_resource("figures", "mem_mb"),
        runtime=job_resource("figures", "runtime"),
    log:
        f"{RESULTS}/{{scene}}/logs/fig3.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/fig3.tsv"
    params:
        figure="assembly",
    script:
        "../scripts/figure.py"


rule fig_reactions:
    input:
        f"{RESULTS}/{{scene}}/compaction.nc",
    output:
        report(f"{RESULTS}/{{scene}}/figures/fig4-7_reactions.png",
               caption="../report/fig4.rst", category="{scene}"),
    resources:
        mem_mb=job_resource("figures", "mem_mb"),
        runtime=job_resource("figures", "runtime"),
    log:
        f"{RESULTS}/{{scene}}/logs/fig4.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/fig4.tsv"
    params:
        figure="reactions",
    script:
        "../scripts/figure.py"


rule fig_stresses:
    input:
        f"{RESULTS}/{{scene}}/compaction.nc",
    output:
        report(f"{RESULTS}/{{scene}}/figures/fig5-8_stresses.png",
               caption="../report/fig5.rst", category="{scene}"),
    resources:
        mem_mb=job_resource("figures", "mem_mb"),
        runtime=job_resource("figures", "runtime"),
    log:
        f"{RESULTS}/{{scene}}/logs/fig5.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/fig5.tsv"
    params:
        figure="normal_stresses",
    script:
        "../scripts/figure.py"


rule fig_sigma33:
    input:
        f"{RESULTS}/{{scene}}/field.nc",
    output:
        report(f"{RESULTS}/{{scene}}/figures/fig9_sigma33.png",
               caption="../report/fig9.rst", category="{scene}"),
    resources:
        mem_mb=job_resource("figures", "mem_mb"),
        runtime=job_resource("figures", "runtime"),
    log:
        f"{RESULTS}/{{scene}}/logs/fig9.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/fig9.tsv"
    params:
        figure="sigma33_midsection",
    script:
        "../scripts/figure.py"


rule fig_sigma1:
    input:
        f"{RESULTS}/{{scene}}/field.nc",
    output:
        report(f"{RESULTS}/{{scene}}/figures/fig10_sigma1.png",
               caption="../report/fig10.rst", category="{scene}"),
    resources:
        mem_mb=job_resource("figures", "mem_mb"),
        runtime=job_resource("figures", "runtime"),
    log:
        f"{RESULTS}/{{scene}}/logs/fig10.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/fig10.tsv"
    params:
        figure="principal_trajectories",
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
    script:
        "../scripts/sweep_figures.py"
