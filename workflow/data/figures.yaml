# The paper's figures of a scene: the one rule `figure` (workflow/rules/figures.smk) draws
# each into results/{scene}/figures/{name}.png for every scene whose outputs ask for figures.
# name:
#   input:    the scene's dataset it is drawn from (initial, settled, compaction, spheres, field)
#   function: the function of granular.plots.paper that draws it
#   caption:  its caption in the report (snakemake --report)
fig2_settling:
  input: settled
  function: settling_snapshot
  caption: >-
    Paper Fig. 2: the particles settling under gravity at the snapshot time (t = 1 s for the
    paper scenes), in the box and its global coordinates.
fig3-6_assembly:
  input: settled
  function: assembly
  caption: >-
    Paper Figs. 3 (μ = 0) and 6 (μ = 0.3): the assembly at the end of settling, each particle
    coloured by the sum of its inter-particle contact force magnitudes Σ|F_ij| (N).
fig4-7_reactions:
  input: compaction
  function: reactions
  caption: >-
    Paper Figs. 4 (μ = 0) and 7 (μ = 0.3): vertical reactions of the top and bottom walls, the
    weight, and the mean reaction of the four lateral walls during compaction by the moving
    top wall.
fig5-8_stresses:
  input: compaction
  function: normal_stresses
  caption: >-
    Paper Figs. 5 (μ = 0) and 8 (μ = 0.3): normal stresses during compaction, by volume
    averaging of contact forces (Eq. 1, thin lines) and from the mean wall reactions (Eq. 2,
    bold lines).
fig9_sigma33:
  input: field
  function: sigma33_midsection
  caption: >-
    Paper Fig. 9: σ_33 on the vertical mid-section, from representative spheres interpolated
    by 3-D cubic splines, at the end of the first (settling) stage.
fig10_sigma1:
  input: field
  function: principal_trajectories
  caption: >-
    Paper Fig. 10: trajectories of the major principal stress σ_1 (its eigenvector n_1) on the
    vertical mid-section, at the end of the first stage.
