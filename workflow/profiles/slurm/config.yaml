# Workflow profile for a SLURM cluster (snakemake-executor-plugin-slurm), Snakemake 9 syntax:
#   snakemake --workflow-profile workflow/profiles/slurm
# workflow/profiles/slurm/README.md explains each entry. Every job asks for its own
# threads, mem_mb and runtime (minutes), computed from its scene by
# granular.pipeline.resources.job_resources (workflow/rules/common.smk); the rules without a scene
# (tables, catalog, sweep summaries) take default-resources.
executor: slurm
jobs: 100                     # SLURM jobs queued or running at once
# A job killed at its time limit (or for memory, or with its node) is submitted again: the
# simulation resumes from <output>.checkpoint.npz (every checkpoint.interval s of simulated
# time), and each attempt asks for `attempt` times the runtime and 1.5x the memory.
retries: 3
rerun-incomplete: true
keep-going: true
latency-wait: 60              # s to wait for outputs to appear on a shared file system
default-resources:
  mem_mb: 1000
  runtime: 15
  # slurm_partition: "<partition>"   # else the cluster's default partition
  # slurm_account: "<account>"       # else guessed from sacct
# set-resources:                      # override a rule's request, e.g. at a partition's limit
#   settle:
#     runtime: 2880
