# The default config as it was on 2026-12-23, less the studies added after it (engines,
# structure, wall share, box fit) and with the paper scenes' 8 seeds of that day (24 since):
# the simulations that benchmarks/job_times.py's before/after runs of the default workflow
# compare, so that trees of either side run the same ones: 269 jobs up to 364e6db, 209 since
# a settle generates its own particles (initial.nc only for the paper's two scenes).
#   python benchmarks/job_times.py --run OLD NEW --configfile config/config.yaml \
#       benchmarks/configs/default_269.yaml
studies:
  engines: {enabled: false}
  structure: {enabled: false}
  wall_share: {enabled: false}
  box_fit: {enabled: false}
scenes:
  paper_mu0: {seeds: 8}
  paper_mu0.3: {seeds: 8}
