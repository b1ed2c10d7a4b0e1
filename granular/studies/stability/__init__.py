"""Stability suite: scenes that stress the numerics, each run with ``dt: auto`` and with a
deliberately too large explicit time step.

Units: SI (s, m, kg, J); overlaps are fractions of the smaller radius of a contact; energy
growth is relative to the energy scale S, the largest kinetic + elastic energy of the run.

For every case (:func:`cases`):

``auto``
    the scene with ``dt: auto`` runs for its duration with the engine's guard on. Recorded:
    whether it finished (stable) or the guard stopped it (the message), the largest overlap,
    and the energy behaviour: the balance ``B = kinetic + elastic + gravitational potential
    - work of the moving walls`` (:meth:`granular.engine.engine.Engine.energies`), which no
    source can raise, sampled through the run; ``energy_growth = max_t (B(t) - B(0))/S``.
    Without a source B may only fall (damping, friction) or stay (undamped, frictionless).
``refused``
    the scene with an explicit ``integrator.dt`` of ``FACTOR`` times its stability bound is
    refused by :class:`granular.model.timestep.TimeStepError`; recorded: the message, and whether
    it names the bound (``stability bound`` and its value).
``forced``
    the same dt forced past the check (``Engine(scene, particles, dt=...)``), run as a
    workflow stage runs: through :func:`granular.pipeline.simulation.guarded`, which on a guard
    stop keeps the last good state in ``<out>.lastgood.nc`` and writes no output. Recorded:
    whether the guard stopped it, which guard (energy jump, overlap, non-finite), when, the
    message (it names the time, the particle, the overlap or energy jump and a suggested dt),
    that no output file was written, and that the kept state reads back with finite values
    only.

The deep column (:func:`deep_column_case`, N = 20 000 by default) settles for a short time
only (its N and duration are parameters); its largest overlap is where the weight of the
column loads the bottom.

:func:`suite_dataset` collects the records over a ``case`` dimension; :func:`markdown`
writes the table from that dataset only.

Modules: :mod:`.cases` (the scenes), :mod:`.trial` (running one case: dt auto, refused, forced),
:mod:`.report` (the records' dataset and the Markdown table), :mod:`.stages` (the workflow's
file-to-file steps).
"""
