# The default config less the studies added after 2026-12-23 (engines, structure, wall share,
# box fit): the 269 jobs that benchmarks/job_times.py's before/after runs of the default
# workflow compare, so that trees of either side run the same jobs.
#   python benchmarks/job_times.py --run OLD NEW --configfile config/config.yaml \
#       benchmarks/configs/default_269.yaml
studies:
  engines: {enabled: false}
  structure: {enabled: false}
  wall_share: {enabled: false}
  box_fit: {enabled: false}
