# ParaView files, the sweep summaries, the paper's table and the catalog of datasets.


rule vtp:
    input:
        settled=scene_input("settled"),
        final=scene_input("compaction"),
    output:
        settled=f"{RESULTS}/{{scene}}/settled.vtp",
        final=f"{RESULTS}/{{scene}}/final.vtp",
    log:
        f"{RESULTS}/{{scene}}/logs/vtp.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/vtp.tsv"
    resources:
        mem_mb=job_resource("vtp", "mem_mb"),
        runtime=job_resource("vtp", "runtime"),
    params:
        code=code_of("vtp"),
    script:
        "../scripts/vtp.py"


rule sweep_summary:
    input:
        sweep_cases_compaction,
    output:
        f"{RESULTS}/sweeps/{{sweep}}/summary.nc",
    log:
        f"{RESULTS}/sweeps/{{sweep}}/logs/summary.log",
    benchmark:
        f"{RESULTS}/sweeps/{{sweep}}/benchmarks/summary.tsv"
    params:
        code=code_of("sweep-summary"),
        coords=sweep_case_coords,
    script:
        "../scripts/sweep_summary.py"


rule paper_reference:
    input:
        "workflow/data/paper_values.yaml",
    output:
        f"{RESULTS}/paper_reference.nc",
    log:
        f"{RESULTS}/logs/paper_reference.log",
    params:
        code=code_of("paper-reference"),
    script:
        "../scripts/paper_reference.py"


rule stress_table:
    input:
        compaction=table_compactions,
        reference=f"{RESULTS}/paper_reference.nc",
    output:
        nc=f"{RESULTS}/tables/stress_ensemble.nc",
        csv=report(
            f"{RESULTS}/tables/stress_tensors.csv",
            caption="../report/table.rst",
            category="tables",
        ),
        md=f"{RESULTS}/tables/stress_tensors.md",
        png=report(
            f"{RESULTS}/tables/stress_tensors.png",
            caption="../report/table_figure.rst",
            category="tables",
        ),
    log:
        f"{RESULTS}/logs/stress_table.log",
    params:
        code=code_of("stress-table"),
        members=table_members(),
    script:
        "../scripts/stress_table.py"


rule catalog:
    input:
        dataset_targets(),
    output:
        report(
            f"{RESULTS}/catalog.csv",
            caption="../report/catalog.rst",
            category="datasets",
        ),
    log:
        f"{RESULTS}/logs/catalog.log",
    params:
        code=code_of("catalog"),
    script:
        "../scripts/catalog.py"
