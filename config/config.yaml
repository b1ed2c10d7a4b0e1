# The default run: the paper's two scenes (Balevičius & Markauskas 2007, section 3.2) and a
# friction x particle-count sweep. Validated against workflow/schemas/config.schema.yaml.
results: results

# The scene every entry below starts from: keys of granular/model/scene.schema.yaml (units SI);
# omitted keys take the paper's values.
base:
  particles:
    count: 1980
    radius_min: 0.030
    radius_max: 0.035
    total_mass: 143.7
    cell_size: 0.1
  box:
    lower: [0.0, 0.0, 0.0]
    upper: [0.7, 0.6, null]
    walls: [x_min, x_max, y_min, y_max, z_min]

# Named scenes: `scene` overrides the base; `outputs` lists what the scene wants (the DAG holds
# only the rules these need): initial, settled, compaction, spheres, field, figures, vtp (a
# settle generates its own particles: initial.nc is written only where it is listed);
# `reference` names the paper's case (workflow/data/paper_values.yaml) for the tables;
# `seeds` realisations (its own seed and the next ones) give the table its spread, the
# figures are drawn from the first. 24, not 8: the first 8 frictionless members looked like
# two modes of sigma_11, which 24 do not bear out (results/studies/structure.md).
scenes:
  paper_mu0:
    scene: {contact: {friction: 0.0}}
    outputs: [initial, figures, vtp]
    reference: mu0
    seeds: 24
  paper_mu0.3:
    scene: {contact: {friction: 0.3}}
    outputs: [initial, figures, vtp]
    reference: mu0.3
    seeds: 24

# Sweeps: every combination of friction, count and seed is a case under results/sweeps/{name}/.
# Count changes at fixed box and total mass; radii and generation cell scale by
# (base count/N)^(1/3) unless keep_radii is true.
sweeps:
  default:
    friction: [0.0, 0.1, 0.3, 0.5]
    count: [1980, 4000, 8000]
    seeds: [1, 2, 3]
    keep_radii: false
    scene: {}

# what this run produces
run: [paper_mu0, paper_mu0.3]
run_sweeps: [default]

# representative spheres and the interpolated stress field (paper, section 3.3)
analysis:
  spheres:
    state: settled      # the paper's Figs. 9-10: the end of the first stage
    spacing: 0.1        # m
    radius: 0.15        # m: about 60 particles a sphere (0.1 m: 18, too noisy for sigma_1 directions)
  field:
    spacing: 0.02       # m

# the studies (defaults: workflow/schemas/config.schema.yaml); the sensitivity study varies
# what the paper leaves open, each variant on the first `seeds` of the table scenes' ensembles:
# the box at the same area, the settling threshold (judged on the translational energy, as
# LIGGGHTS' compute ke, since a caged frictional particle may keep spinning), and the
# representative spheres' radius; the box fit (studies.box_fit: its grid of boxes is the
# schema's default) runs the table scenes in boxes about this one and fits the paper's
studies:
  sensitivity:
    seeds: 4
    variants:
      - {name: box_0.6x0.7, scene: {box: {upper: [0.6, 0.7, null]}}}
      - {name: box_0.648x0.648, scene: {box: {upper: [0.648, 0.648, null]}}}
      - name: settle_1e-3J_translational
        scene: {settle: {kinetic_energy_threshold: 1.0e-3, energy: translational}}
      - name: settle_1e-4J_translational
        scene: {settle: {kinetic_energy_threshold: 1.0e-4, energy: translational}}
      - name: settle_1e-5J_translational
        scene: {settle: {kinetic_energy_threshold: 1.0e-5, energy: translational}}
    sphere_radii: [0.1, 0.2]     # m, against analysis.spheres.radius
  janssen:                       # walls of their own friction: results/studies/janssen.*
    side: 0.4                    # m, the columns' side D
    heights: [1, 2, 4, 6, 8]     # fill heights in D
    wall_friction: [0.1, 0.3, 0.5]
    particle_friction: 0.5
