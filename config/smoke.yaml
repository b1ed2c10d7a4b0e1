# A tiny scene through the whole pipeline, for CI (about a minute):
#   snakemake -c 2 --configfile config/smoke.yaml
# Snakemake merges this file into config/config.yaml; `run` and `run_sweeps` (lists replace
# lists) select the smoke scenes and sweep.
results: results/smoke

scenes:
  smoke_mu0: &smoke
    scene:
      particles: {count: 24, total_mass: null}
      box: {upper: [0.3, 0.2, null]}
      settle:
        kinetic_energy_threshold: 5.0e-5
        window: 0.2
        max_time: 10.0
        snapshot_times: [0.2]
      compact: {duration: 0.1}
      contact: {friction: 0.0}
    outputs: [initial, figures, vtp]
    reference: mu0
    seeds: 3
  smoke_mu0.3:
    <<: *smoke
    scene:
      particles: {count: 24, total_mass: null}
      box: {upper: [0.3, 0.2, null]}
      settle:
        kinetic_energy_threshold: 5.0e-5
        window: 0.2
        max_time: 10.0
        snapshot_times: [0.2]
      compact: {duration: 0.1}
      contact: {friction: 0.3}
    reference: mu0.3

sweeps:
  smoke:
    friction: [0.0, 0.3]
    count: [24, 36]
    seeds: [1, 2]
    keep_radii: true
    scene:
      particles: {count: 24, total_mass: null}
      box: {upper: [0.3, 0.2, null]}
      settle: {kinetic_energy_threshold: 5.0e-5, window: 0.2, max_time: 10.0, snapshot_times: []}
      compact: {duration: 0.05}

run: [smoke_mu0, smoke_mu0.3]
run_sweeps: [smoke]

analysis:
  spheres: {state: settled, spacing: 0.1, radius: 0.1}
  field: {spacing: 0.05}

# the studies, shortened
studies:
  sensitivity:
    seeds: 2
    variants:
      - {name: box_0.2x0.3, scene: {box: {upper: [0.2, 0.3, null]}}}
      - name: settle_2.5e-5J_translational
        scene: {settle: {kinetic_energy_threshold: 2.5e-5, energy: translational}}
    sphere_radii: [0.08]
  analytic: {repeat: 1}
  compaction: {duration: 0.05}
  stability: {duration: 0.1}
  janssen: {side: 0.15, heights: [1, 2], wall_friction: [0.3], max_time: 5.0}
  deep_column: {enabled: false}
  engines: {seeds: 2}
  wall_share: {seeds: 2, variants: {liggghts: liggghts}}
  box_fit: {seeds: 2, scenes: [smoke_mu0], boxes: [[0.28, 0.2], [0.3, 0.22]]}
