# The default run: the paper's two scenes (Balevičius & Markauskas 2007, section 3.2).
# `base` is a scene (keys of granular/schemas/scene.schema.yaml; omitted keys take the
# paper's values); each entry of `scenes` overrides parts of it.
results: results

base:
  particles:
    count: 1980
    radius_min: 0.030
    radius_max: 0.035
    total_mass: 143.7
  box:
    lower: [0.0, 0.0, 0.0]
    upper: [0.7, 0.6, null]
    walls: [x_min, x_max, y_min, y_max, z_min]

scenes:
  paper_mu0:
    contact: {friction: 0.0}
  paper_mu0.3:
    contact: {friction: 0.3}

# the scenes this run produces
run: [paper_mu0, paper_mu0.3]

# representative spheres and the interpolated stress field (paper, section 3.3)
analysis:
  spheres:
    state: settled      # the paper's Figs. 9-10: the end of the first stage
    spacing: 0.1        # m
    radius: 0.1         # m
  field:
    spacing: 0.02       # m
