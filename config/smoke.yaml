# A tiny scene through the same pipeline, for CI (seconds):
#   snakemake -c 2 --configfile config/smoke.yaml
# Snakemake merges this file into config/config.yaml, so the smoke scenes carry all their
# overrides themselves and `run` (a list, which replaces the default one) selects them.
results: results/smoke

scenes:
  smoke_mu0: &smoke
    particles: {count: 12, total_mass: null}
    box: {upper: [0.3, 0.2, null]}
    settle:
      kinetic_energy_threshold: 5.0e-5
      window: 0.2
      max_time: 10.0
      snapshot_times: [0.2]
    compact: {duration: 0.1}
    contact: {friction: 0.0}
  smoke_mu0.3:
    <<: *smoke
    contact: {friction: 0.3}

run: [smoke_mu0, smoke_mu0.3]
