# The paper's frictional scene (mu = 0.3) in a steel box: walls of their own material
# (docs/physics.md, "Wall materials"). Run it by hand, stage by stage:
#   granular run config/scenes/steel_walls.yaml --stage generate --out initial.nc
#   granular run config/scenes/steel_walls.yaml --stage settle --from initial.nc --out settled.nc
#   granular run config/scenes/steel_walls.yaml --stage compact --from settled.nc --out compaction.nc
# Steel: E = 200 GPa, nu = 0.29, G = 79 GPa. Against the paper's soft particles (E = 0.3 MPa)
# steel is as good as rigid: E* = E/(1 - nu^2), twice the particles' own pair value, so dt: auto
# is 1/sqrt(2) of the paper scene's and the log says the walls set it. The friction of the
# particles on polished steel is taken lower than between the particles.
name: paper_mu0.3_steel_walls
contact: {friction: 0.3}
wall_material:
  youngs_modulus: 2.0e+11
  poisson_ratio: 0.29
  shear_modulus: 7.9e+10
  friction: 0.2
