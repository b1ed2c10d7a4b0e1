# generate -> settle -> compact, one dataset each under results/{scene}/.


rule generate:
    output:
        f"{RESULTS}/{{scene}}/initial.nc",
    log:
        f"{RESULTS}/{{scene}}/logs/generate.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/generate.tsv"
    threads: job_threads("generate")
    resources:
        mem_mb=job_resource("generate", "mem_mb"),
        runtime=job_resource("generate", "runtime"),
    params:
        code=code_of("generate"),
        scene=stage_params("generate"),
        name=scene_name,
    script:
        "../scripts/generate.py"


rule settle:
    input:
        scene_input("initial"),
    output:
        f"{RESULTS}/{{scene}}/settled.nc",
    log:
        f"{RESULTS}/{{scene}}/logs/settle.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/settle.tsv"
    threads: job_threads("settle")
    resources:
        mem_mb=job_resource("settle", "mem_mb"),
        runtime=job_resource("settle", "runtime"),
    params:
        code=code_of("settle"),
        scene=stage_params("settle"),
        name=scene_name,
    script:
        "../scripts/settle.py"


rule compact:
    input:
        scene_input("settled"),
    output:
        f"{RESULTS}/{{scene}}/compaction.nc",
    log:
        f"{RESULTS}/{{scene}}/logs/compact.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/compact.tsv"
    threads: job_threads("compact")
    resources:
        mem_mb=job_resource("compact", "mem_mb"),
        runtime=job_resource("compact", "runtime"),
    params:
        code=code_of("compact"),
        scene=stage_params("compact"),
        name=scene_name,
    script:
        "../scripts/compact.py"
