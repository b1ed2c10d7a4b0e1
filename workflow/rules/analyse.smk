# spheres -> field: the stress inside the packing (paper, section 3.3).


rule spheres:
    input:
        scene_input(ANALYSIS["spheres"]["state"]),
    output:
        f"{RESULTS}/{{scene}}/spheres.nc",
    log:
        f"{RESULTS}/{{scene}}/logs/spheres.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/spheres.tsv"
    resources:
        mem_mb=job_resource("spheres", "mem_mb"),
        runtime=job_resource("spheres", "runtime"),
    params:
        code=code_of("spheres"),
        spacing=ANALYSIS["spheres"]["spacing"],
        radius=ANALYSIS["spheres"]["radius"],
    script:
        "../scripts/spheres.py"


rule field:
    input:
        scene_input("spheres"),
    output:
        f"{RESULTS}/{{scene}}/field.nc",
    log:
        f"{RESULTS}/{{scene}}/logs/field.log",
    benchmark:
        f"{RESULTS}/{{scene}}/benchmarks/field.tsv"
    resources:
        mem_mb=job_resource("field", "mem_mb"),
        runtime=job_resource("field", "runtime"),
    params:
        code=code_of("field"),
        spacing=ANALYSIS["field"]["spacing"],
    script:
        "../scripts/field.py"
