"""Janssen's column as a validation of walls of their own friction.

Units: SI (m, kg, N, kg/m^3); the wall-stress ratio K and friction coefficients are
dimensionless.

Square columns of side D, filled to several heights H with frictional particles and settled
as the settle stage does, with lateral walls of friction mu_w. Janssen's analysis (a
vertical stress uniform over a cross-section, a horizontal one K times it, wall friction
fully mobilised) gives the weight on the bottom

    W_bottom = rho_b g A lambda (1 - exp(-H/lambda)),   lambda = D/(4 mu_w K),

so the apparent mass ``W_bottom/g`` follows the filled mass ``M = rho_b A H`` at first and
saturates at ``rho_b A lambda``. The fit is made in masses, ``M_app = m_s (1 - exp(-M/m_s))``
with ``m_s = rho_b A lambda``, which needs no fill height; the bulk density measured inside the
columns then gives lambda and K.

Modules: :mod:`.columns` (the column scenes and one settled column's measurements),
:mod:`.report` (the Markdown), :mod:`.stages` (the workflow's file-to-file steps); Janssen's
fit is :mod:`granular.analysis.janssen`, the figure :func:`granular.plots.studies.janssen`.
"""
