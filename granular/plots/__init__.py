"""Figures, drawn from the project's datasets only; every figure is one PNG written
atomically.

- :mod:`granular.plots.style`     sizes, rc style, colours, the figure context and the
  atomic PNG writer (matplotlib's Agg backend)
- :mod:`granular.plots.render3d`  3-D views: orthographic projection, shaded spheres by the
  painter's algorithm, the box and its axes
- :mod:`granular.plots.paper`     the paper's Figs. 2-10 and the series they draw
- :mod:`granular.plots.sweeps`    the figures of a friction x particle-count sweep
- :mod:`granular.plots.tables`    the paper's table as a figure: each quantity's ensemble
  against the paper's value
- :mod:`granular.plots.studies`   the figures of the studies (error against run time,
  sensitivity, Janssen's columns)

Nothing is imported here (matplotlib loads on first use of a module). This layer reads
datasets (:mod:`granular.io`) and computes with :mod:`granular.analysis`; it never imports
the engine or numba.
"""
