# ParaView files, the sweep summaries, the paper's table and the catalog of datasets.


rule vtp:
    input:
        settled=f"{RESULTS}/{{scene}}/settled.nc",
        final=f"{RESULTS}/{{scene}}/compaction.nc",
    output:
        settled=f"{RESULTS}/{{scene}}/settled.vtp",
        final=f"{RESULTS}/{{scene}}/final.vtp",
    resources:
        mem_mb=job_resource("vtp", "mem_mb"),
        runtime=job_resource("vtp", "runtime"),
    log:
        f"{RESULTS}/{{scene}}/logs/vtp.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/vtp.tsv"
    script:
        "../scripts/vtp.py"


rule sweep_summary:
    input:
        sweep_cases_compaction,
    output:
        f"{RESULTS}/sweeps/{{sweep}}/summary.nc",
    params:
        coords=sweep_case_coords,
    log:
        f"{RESULTS}/sweeps/{{sweep}}/logs/summary.log",
    benchmark:
        f"{RESULTS}/sweeps/{{sweep}}/benchmarks/summary.tsv"
    script:
        "../scripts/sweep_summary.py"


rule paper_reference:
    input:
        "workflow/data/paper_values.yaml",
    output:
        f"{RESULTS}/paper_reference.nc",
    log:
        f"{RESULTS}/logs/paper_reference.log",
    script:
        "../scripts/paper_reference.py"


rule stress_table:
    input:
        compaction=lambda wildcards: [f"{RESULTS}/{n}/compaction.nc" for n in table_scenes()],
        reference=f"{RESULTS}/paper_reference.nc",
    output:
        csv=report(f"{RESULTS}/tables/stress_tensors.csv", caption="../report/table.rst",
                   category="tables"),
        md=f"{RESULTS}/tables/stress_tensors.md",
    params:
        scenes=table_scenes(),
        references=[config["scenes"][n]["reference"] for n in table_scenes()],
    log:
        f"{RESULTS}/logs/stress_table.log",
    script:
        "../scripts/stress_table.py"


rule catalog:
    input:
        dataset_targets(),
        study_dataset_targets(),
    output:
        report(f"{RESULTS}/catalog.csv", caption="../report/catalog.rst", category="datasets"),
    params:
        results=RESULTS,
    log:
        f"{RESULTS}/logs/catalog.log",
    script:
        "../scripts/catalog.py"
