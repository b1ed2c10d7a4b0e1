# A tiny scene through the same pipeline, for CI: 2 layers of a 0.3 x 0.2 m box.
results: results/smoke

base:
  particles:
    count: 12
    radius_min: 0.030
    radius_max: 0.035
    total_mass: null
  box:
    lower: [0.0, 0.0, 0.0]
    upper: [0.3, 0.2, null]
    walls: [x_min, x_max, y_min, y_max, z_min]
  settle:
    kinetic_energy_threshold: 1.0e-5
    window: 0.2
    max_time: 5.0
    snapshot_times: [0.2]
  compact:
    duration: 0.1

scenes:
  smoke_mu0:
    contact: {friction: 0.0}
  smoke_mu0.3:
    contact: {friction: 0.3}
