"""Error against run time of the two integrators, Gear-5 and velocity Verlet.

Units: SI (s, m, kg, m/s); errors are relative (dimensionless); run times are wall-clock
seconds of :func:`time.perf_counter` around :meth:`granular.engine.engine.Engine.run` (or
:func:`granular.engine.runs.compact`), taken after a warm-up run so that numba compilation
and cache loading are excluded, the best of ``repeat`` runs.

Cases and their closed forms (docs/formulas.md, "Analytic impacts"; the law of docs/physics.md):

``hooke``
    Two equal spheres (R = 0.03 m, the paper's material) meet head-on at 1 m/s along an
    oblique line, linear spring-dashpot (alpha = 1, gamma_n = 60 1/s), no gravity, no
    friction: contact duration ``t_c = pi/w_d``, ``w_d^2 = k/m_ij - gamma_n^2/4`` and
    restitution ``e = exp(-gamma_n t_c/2)`` (the contact ends when h returns to 0).
``hertz``
    The same pair, undamped Hertz law: contact duration
    ``t_c = 2 (h_max/v) int_0^1 dx/sqrt(1 - x^(5/2))``, peak overlap
    ``h_max = (15 m* v^2/(16 E* sqrt(R*)))^(2/5)`` and rebound speed = approach speed.
``sliding``
    A sphere (R = 0.03 m, E = 10 MPa) resting on the floor at its static overlap h_s and
    launched at v0 = 1 m/s without spin, mu = 0.3, gravity: it slides until ``t*`` and then
    rolls at ``v_f``. With the lever L = R - h_s of the wall contact (granular.engine.contact) the
    rigid-body closed forms are ``t* = v0/(mu g (1 + m L^2/I))`` and
    ``v_f = v0/(1 + I/(m L^2))`` (2 v0/(7 mu g) and 5 v0/7 for L = R; the correction is
    1e-4 here). The tangential dashpot is raised to gamma_t = 200 1/s so that the elastic
    stick oscillation after t* (a property of the model, not of the integrator) has died
    out, to 1e-13, when v_f is read at the end of the run.

Measurement (exact for the discrete trajectory, so that what is measured is the
integrator's error and not the sampling's): the pair moves freely before and after the
contact, so the contact start and end are the zero crossings of the free-flight lines,
``t - h/h'``, before (the initial state) and after (the final state, once Gear-5's higher
derivatives have rung down after separation). The peak overlap is the maximum of the cubic
Hermite interpolant of (h, h') between the two per-step samples around h' = 0 (error
O(dt^4)). The transition time is where the slip velocity ``v - w L`` of the sliding phase
(linear in time: constant forces) reaches zero, extrapolated from the last two sliding
samples; the final speed is v at the end. A contact that starts part way through a step
makes an impact's error depend on where: each impact is run with the contact starting at
PHASES of a step and the largest error is kept. Sampling does not change a trajectory
(samples fall on whole steps), so the run time is measured on an unsampled run of the same
steps.

The paper's scene (:func:`compaction_rows`): the compaction stage of the paper from the
workflow's settled state at several time steps (``dt = interval/n``, so that every run
samples at the same instants), compared with the same scheme's run at REFERENCE_FRACTION
(self-convergence; the two schemes' references are compared too): the largest difference of
sigma_33 (Eq. 1) and of the bottom reaction over the run relative to their largest
magnitude, and the RMS difference of the final positions relative to the mean radius. The
compaction lasts ``duration`` (0.2 s by default instead of the paper's 1 s) to keep the
study affordable.

:func:`summarise` fits the observed order (the slope of log error against log dt over the
asymptotic range ``dt_fraction <= FIT_MAX_FRACTION``) and finds the largest dt_fraction that
keeps a quantity within a target accuracy; :func:`figure` and :func:`markdown` draw the
figure and the table from the summary dataset only.

Modules: :mod:`.closed_forms` (the analytic answers), :mod:`.measure` (reading them off a
sampled run), :mod:`.cases` (the analytic cases and their runs), :mod:`.compaction` (the
paper's compaction at several time steps), :mod:`.summary` (row datasets, fitted orders, the
recommendation), :mod:`.report` (the Markdown table), :mod:`.stages` (the workflow's
file-to-file steps); the figure is :func:`granular.plots.studies.error_vs_runtime`.
"""
