# The workflow profile of a local run: Snakemake reads it for a Snakefile at the top of the
# repository unless --workflow-profile names another (workflow/profiles/slurm for a cluster).
#
# Snakemake's defaults re-run its scheduler every second while jobs wait for cores
# (max-jobs-per-timespan 100/1s schedules a re-evaluation after each pass), and each pass
# recomputes every ready job's params and resources and, with the ILP scheduler, solves an
# integer programme in a CBC subprocess: about a third of a core on 2 cores
# (benchmarks/README.md, "Start-up"). A local run needs neither: jobs are started as soon as
# one finishes, the greedy scheduler honours the rules' priority, and there are no temp()
# files for the ILP to weigh. The timespan is also how long Snakemake waits at its end for
# its last re-evaluation timer, so it stays short.
scheduler: greedy
max-jobs-per-timespan: 100/5s
