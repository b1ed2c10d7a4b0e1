# Values reported by Balevičius & Markauskas (2007), "Numerical stress analysis of granular
# material", Mechanika 4(66), section 3.3, transcribed from the paper for comparison.
# The workflow turns this file into results/paper_reference.nc; tables read that dataset.
source: "Balevicius R., Markauskas D. (2007) Numerical stress analysis of granular material, section 3.3"
cases:
  mu0:
    friction: 0.0
    # Eq. (1) stress tensor at t = 1 s of compaction (Pa), rows i = x, y, z
    stress_eq1: [[-1663.1, 3.5, 16.6], [3.5, -1550.2, 4.3], [16.6, 4.3, -1637.0]]
    vertical_strain: -0.0092          # -9.2 per mille
    eq1_eq2_difference_max: 0.06      # "difference in stress sigma_33, reaching up to 6 %"
    equilibrium_error_min: 0.004      # "error, ranging from 0.4 % to 3 %"
    equilibrium_error_max: 0.03
    lateral_weight_fraction: .nan     # not reported for frictionless walls
  mu0.3:
    friction: 0.3
    stress_eq1: [[-1299.80, 0.423, -0.413], [0.221, -1284.66, -21.43], [-0.422, -22.51, -1516.53]]
    vertical_strain: -0.0086
    eq1_eq2_difference_max: 0.03      # "difference up to 3 %"
    equilibrium_error_min: .nan
    equilibrium_error_max: .nan
    lateral_weight_fraction: 0.10     # "about 10 % of the material weight is transmitted to the vertical walls"
