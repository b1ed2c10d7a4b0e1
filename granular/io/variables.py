"""The one table of the variables the package writes: each variable's dims, units and long
name, for every netCDF dataset (and the point arrays of the ParaView files).

Units are UDUNITS strings, SI throughout (``"1"`` for a dimensionless number); an empty unit
means a text variable, which gets no ``units`` attribute. Long names are ``str.format``
templates: a few study variables name a setting of the run (``{target:g}``) that the writer
passes as a keyword (:func:`attributes`).

Keys are the variable names in the files. A name that means different things in different
datasets has no bare key, only one ``section:name`` key per meaning; a writer names its
section (``dataset="field"``) and :func:`entry` looks up ``section:name`` first, then
``name``. The sections are ``state``, ``settle``, ``compaction``, ``trajectory``,
``spheres``, ``field``, ``sweep``, ``paper``, ``ensemble``, ``sensitivity``, ``analytic``,
``stability``, ``janssen``, ``engines``, ``wall_share``, ``structure`` and ``box_fit``. The dims are
those of the first dataset that has the variable; a dataset that stacks it along another
dimension (trajectory frames over ``time``, study rows over ``run``) passes its own dims.
"""

from typing import NamedTuple

import numpy as np
import xarray as xr

from ..analysis.quantities import FIELD_QUANTITIES, QUANTITIES


class Entry(NamedTuple):
    """One variable: its dimensions, UDUNITS units ('' for text) and long name (template)."""
    dims: tuple
    units: str
    long_name: str


VARIABLES = {
    # -- state: every state file (initial.nc, settled.nc, compaction.nc's final state)
    "position": Entry(("particle", "i"), "m", "particle centre"),
    "velocity": Entry(("particle", "i"), "m s-1", "particle velocity"),
    "angular_velocity": Entry(("particle", "i"), "rad s-1", "particle angular velocity"),
    "radius": Entry(("particle",), "m", "particle radius"),
    "mass": Entry(("particle",), "kg", "particle mass"),
    "contact_first": Entry(("contact",), "1", "first particle of the contact"),
    "contact_second": Entry(("contact",), "1", "second particle, or -1-wall_index for a wall"),
    "contact_force": Entry(("contact", "i"), "N", "contact force on first from second"),
    "contact_point": Entry(("contact", "i"), "m", "contact point"),
    "tangential_displacement": Entry(("contact", "i"), "m",
                                     "integrated tangential displacement xi of the contact"),
    "lammps_deck": Entry((), "", "LAMMPS input deck of the run that made this dataset"),
    "lammps_restart": Entry(("restart_byte",), "1",
                            "LAMMPS restart file of this state (a lammps settle's end: the "
                            "contacts' tangential histories for a lammps compaction)"),
    "wall_present": Entry(("wall",), "1", "1 where the run has this wall"),
    "wall_position": Entry(("wall",), "m", "wall plane coordinate along its axis"),
    "wall_velocity": Entry(("wall", "i"), "m s-1", "wall velocity"),
    "state_wall_force": Entry(("wall", "i"), "N",
                              "force of the particles on each wall in this state"),
    "state_time": Entry((), "s", "stage time of this state"),

    # -- settle: settled.nc (also kinetic_energy and dt, shared with compaction.nc)
    "settle:time": Entry(("time",), "s", "settling time"),
    "kinetic_energy": Entry(("time",), "J", "kinetic energy"),
    "translational_energy": Entry(("time",), "J", "kinetic energy of translation"),
    "snapshot": Entry(("snapshot",), "s", "requested time"),
    "snapshot_time": Entry(("snapshot",), "s", "time of the snapshot"),
    "snapshot_position": Entry(("snapshot", "particle", "i"), "m",
                               "particle centre at the snapshot"),
    "dt": Entry((), "s", "time step"),

    # -- compaction: compaction.nc
    "compaction:time": Entry(("time",), "s", "compaction time"),
    "wall_force": Entry(("time", "wall", "i"), "N", "force of the particles on the wall"),
    "wall_position_t": Entry(("time", "wall"), "m", "wall coordinate over time"),
    "top_wall_z": Entry(("time",), "m", "top wall height"),
    "compaction:vertical_strain": Entry(
        ("time",), "1", "vertical strain: top wall travel over the initial packing height"),
    "compaction:stress_eq1": Entry(("time", "i", "j"), "Pa",
                                   "stress tensor by volume averaging of contact forces (Eq. 1)"),
    "stress_eq2": Entry(("time", "i"), "Pa", "normal stresses from mean wall reactions (Eq. 2)"),
    "compaction:equilibrium_error": Entry(
        ("time",), "1", "vertical imbalance of all wall reactions and the weight, over the weight"),
    "compaction:lateral_weight_fraction": Entry(
        ("time",), "1", "fraction of the weight carried by the lateral walls"),
    "box_volume": Entry(("time",), "m3", "current box volume"),
    "weight": Entry((), "N", "weight of the particles"),

    # -- trajectory: a trajectory file (position, velocity, angular_velocity over
    #    (time, particle, i); radius, mass, contact_* and wall_force as above)
    "trajectory:time": Entry(("time",), "s", "time"),
    "contact_force_sum": Entry(("time", "particle", "i"), "N",
                               "sum of the contact forces on the particle"),
    "contact_frame": Entry(("contact",), "1", "time index of the contact"),

    # -- spheres: spheres.nc, the representative spheres
    "center": Entry(("sphere", "i"), "m", "centre of the representative sphere"),
    "sphere_radius": Entry(("sphere",), "m", "radius of the sphere"),
    "volume": Entry(("sphere",), "m3", "sphere volume clipped by the walls"),
    "solid_volume": Entry(("sphere",), "m3", "volume of material in the sphere, overlaps excluded"),
    "porosity": Entry(("sphere",), "1", "porosity of the sphere"),
    "spheres:n_particles": Entry(("sphere",), "1", "particles with centre in the sphere"),
    "spheres:stress": Entry(("sphere", "i", "j"), "Pa", "measurement-sphere stress tensor"),
    "lattice_index": Entry(("sphere", "axis"), "1", "index of the sphere on the lattice"),
    "box_lower": Entry(("i",), "m", "lower box corner"),
    "box_upper": Entry(("i",), "m", "upper box corner"),
    "lattice_x": Entry(("lattice_x",), "m", "lattice x coordinates"),
    "lattice_y": Entry(("lattice_y",), "m", "lattice y coordinates"),
    "lattice_z": Entry(("lattice_z",), "m", "lattice z coordinates"),

    # -- field: field.nc, the stress field on the grid (its i, j carry long names)
    "x": Entry(("x",), "m", "x coordinate of the grid point"),
    "y": Entry(("y",), "m", "y coordinate of the grid point"),
    "z": Entry(("z",), "m", "z coordinate of the grid point"),
    "field:i": Entry(("i",), "", "tensor (row) or vector component index"),
    "field:j": Entry(("j",), "", "tensor column index"),
    "principal": Entry(("principal",), "1", "principal stress number, 1 = most compressive"),
    "field:stress": Entry(("x", "y", "z", "i", "j"), "Pa",
                          "stress tensor of the representative spheres interpolated and "
                          "extrapolated by 3-D cubic splines (compression negative)"),
    "principal_stress": Entry(("x", "y", "z", "principal"), "Pa",
                              "principal stress: eigenvalue of the symmetric part of the stress, "
                              "1 = most compressive (most negative)"),
    "principal_direction": Entry(("x", "y", "z", "i", "principal"), "1",
                                 "unit principal direction (eigenvector) of each principal "
                                 "stress, largest-magnitude component positive"),

    # -- sweep: a sweep's summary.nc, one row per case
    "shear_stress": Entry(("case",), "Pa", "shear stress magnitude of Eq. 1"),
    "normal_anisotropy": Entry(("case",), "1", "normal-stress anisotropy of Eq. 1"),
    "stress_ratio": Entry(("case",), "1", "lateral to vertical normal stress ratio (Eq. 1)"),
    "sweep:lateral_weight_fraction": Entry(("case",), "1", "weight fraction on the lateral walls"),
    "sweep:solid_fraction": Entry(("case",), "1", "solid fraction at the start of compaction"),
    "sweep:stress_eq1": Entry(("case", "i", "j"), "Pa", "Eq. 1 stress at the end of compaction"),
    "friction": Entry(("case",), "1", "friction coefficient"),
    "count": Entry(("case",), "1", "particle count N"),
    "sweep:seed": Entry(("case",), "1", "generator seed"),

    # -- paper: paper_reference.nc, the values the paper reports (friction as above)
    "paper:stress_eq1": Entry(("case", "i", "j"), "Pa", "paper: Eq. 1 stress tensor at t = 1 s"),
    "paper:vertical_strain": Entry(("case",), "1", "paper: vertical strain at t = 1 s"),
    "eq1_eq2_difference_max": Entry(("case",), "1", "paper: largest Eq. 1 - Eq. 2 difference"),
    "paper:equilibrium_error_min": Entry(("case",), "1", "paper: smallest equilibrium error"),
    "paper:equilibrium_error_max": Entry(("case",), "1", "paper: largest equilibrium error"),
    "paper:lateral_weight_fraction": Entry(("case",), "1",
                                           "paper: weight fraction on the lateral walls"),

    # -- analytic: the error-against-run-time study's rows (analytic.nc, compaction_dt.nc;
    #    dt as above, over run) ...
    "analytic:case": Entry(("run",), "", "case of the study"),
    "analytic:quantity": Entry(("run",), "", "measured quantity"),
    "scheme": Entry(("run",), "", "integration scheme"),
    "dt_fraction": Entry(("run",), "1",
                         "time step over the case's contact period (integrator.dt_fraction)"),
    "value": Entry(("run",), "1", "measured value (SI units of the quantity)"),
    "exact": Entry(("run",), "1",
                   "closed-form value, or the reference run's (SI units of the quantity)"),
    "error": Entry(("run",), "1", "relative error against the closed form or the reference run"),
    "run_time": Entry(("run",), "s",
                      "wall-clock run time, best of the repeats, compilation excluded"),
    "cpu_time": Entry(("run",), "s",
                      "CPU time of the process over the same runs (best of the repeats)"),
    "bound_fraction": Entry(("run",), "1",
                            "the scheme's single-contact stability bound over the contact period"),
    "stable": Entry(("run",), "1", "1 when the run finished, 0 when the guard stopped it"),
    "reference_difference": Entry(("compaction_case", "compaction_quantity"), "1",
                                  "difference of the Gear-5 and Verlet reference runs"),
    #    ... and its summary (error_vs_runtime.nc): one fit per (case, quantity, scheme)
    "fit_case": Entry(("fit",), "", "case"),
    "fit_quantity": Entry(("fit",), "", "quantity"),
    "fit_scheme": Entry(("fit",), "", "scheme"),
    "order": Entry(("fit",), "1", "observed order: slope of log error vs log dt for "
                                  "dt_fraction <= {fit_max_fraction:g}"),
    "order_points": Entry(("fit",), "1", "number of time steps in the fit"),
    "error_at_default": Entry(("fit",), "1", "relative error at the scheme's default "
                                             "dt_fraction (log-log interpolated)"),
    "fraction_within_target": Entry(("fit",), "1", "largest tested dt_fraction with error <= "
                                                   "{target:g} there and below"),
    "fraction_from_fit": Entry(("fit",), "1",
                               "dt_fraction where the fitted power law reaches {target:g}"),
    "largest_stable_fraction": Entry(("fit",), "1", "largest dt_fraction that ran stably"),
    "exact_to_roundoff": Entry(("fit",), "1",
                               "1 when every error is below {roundoff:g} (round-off)"),
    "recommended_dt_fraction": Entry(("scheme_name",), "1",
                                     "largest tested dt_fraction keeping {critical} within "
                                     "{target:g} in every case"),
    "recommendation_set_by": Entry(("scheme_name",), "", "case/quantity that sets it"),
    "default_dt_fraction": Entry(("scheme_name",), "1",
                                 "dt_fraction of dt: auto when the scene gives none"),

    # -- the same study's summary: the table's ensembles' spread of sigma_33, by compaction case
    "spread_case": Entry(("spread_case",), "", "compaction case of the study"),
    "spread_scene": Entry(("spread_case",), "", "scene whose ensemble gives the spread"),
    "spread_members": Entry(("spread_case",), "1", "members (seeds) of that ensemble"),
    "spread_sigma33_mean": Entry(("spread_case",), "Pa",
                                 "ensemble mean of Eq. 1's s_zz at t = 1 s of compaction"),
    "spread_sigma33_std": Entry(("spread_case",), "Pa",
                                "ensemble standard deviation of Eq. 1's s_zz at t = 1 s"),
    "spread_relative": Entry(("spread_case",), "1",
                             "ensemble standard deviation over the mean's magnitude"),

    # -- stability: the stability suite's records (stability_cases.nc, deep_column.nc)
    "group": Entry(("case",), "", "group of the case"),
    "description": Entry(("case",), "", "the scene"),
    "stability:n_particles": Entry(("case",), "1", "number of particles"),
    "duration": Entry(("case",), "s", "simulated time of the runs"),
    "dt_auto": Entry(("case",), "s", "time step chosen by dt: auto"),
    "dt_bound": Entry(("case",), "s", "stability bound of the scene's stiffest single contact"),
    "dt_forced": Entry(("case",), "s", "the too-large explicit time step of the (last) forced run"),
    "forced_factor": Entry(("case",), "1", "its factor over the stability bound"),
    "forced_stable_factors": Entry(("case",), "",
                                   "smaller factors whose forced runs ran to the end"),
    "auto_outcome": Entry(("case",), "", "outcome of the dt: auto run"),
    "auto_stable": Entry(("case",), "1", "1 when the dt: auto run finished without the guard"),
    "auto_message": Entry(("case",), "", "the guard's message, if it stopped the dt: auto run"),
    "auto_time": Entry(("case",), "s", "simulated time reached by the dt: auto run"),
    "auto_run_time": Entry(("case",), "s", "wall-clock time of the dt: auto run"),
    "max_overlap": Entry(("case",), "1", "largest overlap over the smaller radius (dt: auto run)"),
    "expected_overlap": Entry(("case",), "1",
                              "largest overlap over the radius of the closed form (impacts)"),
    "energy_scale": Entry(("case",), "J", "largest kinetic + elastic energy of the dt: auto run"),
    "energy_growth": Entry(("case",), "1", "largest rise of B = KE + elastic + potential - wall "
                                           "work above its initial value, over the energy scale"),
    "energy_change": Entry(("case",), "1",
                           "final change of B over the energy scale (negative: dissipated)"),
    "wall_work": Entry(("case",), "J", "work done by the moving walls on the particles"),
    "guard_growth": Entry(("case",), "1",
                          "largest rise of B above its running minimum over the scale (guard)"),
    "refused": Entry(("case",), "1", "1 when the scene with the too-large explicit dt was refused"),
    "refusal_message": Entry(("case",), "", "the TimeStepError message"),
    "names_bound": Entry(("case",), "1",
                         "1 when the refusal names the stability bound and its value"),
    "forced_stopped": Entry(("case",), "1", "1 when the guard stopped the forced too-large-dt run"),
    "forced_guard": Entry(("case",), "",
                          "which guard stopped it: energy jump, overlap, non-finite, none"),
    "forced_time": Entry(("case",), "s", "simulated time at which the forced run stopped or ended"),
    "forced_max_overlap": Entry(("case",), "1",
                                "largest overlap of the forced run over the smaller radius"),
    "forced_message": Entry(("case",), "", "the guard's message of the forced run"),
    "output_written": Entry(("case",), "1", "1 when the forced run wrote its output file"),
    "output_finite": Entry(("case",), "1", "1 when every written output value is finite"),
    "lastgood_written": Entry(("case",), "1", "1 when the forced run kept its last good state"),
    "lastgood_finite": Entry(("case",), "1",
                             "1 when the kept last good state is finite throughout"),

    # -- ensemble: tables/stress_ensemble.nc, the table's quantities of every member
    "ensemble:scene": Entry(("scene",), "", "scene whose seeds the ensemble holds"),
    "ensemble:seed": Entry(("seed",), "1", "generator seed of the member"),
    "reference": Entry(("scene",), "", "the paper's case the scene is compared with"),
    "members": Entry(("scene",), "1", "number of members (seeds) of the scene"),
    **{f"ensemble:{q.name}": Entry(("scene", "seed"), q.units, q.long_name)
       for q in QUANTITIES},
    **{f"ensemble:paper_{q.name}": Entry(("scene",), q.units, f"paper: {q.long_name}")
       for q in QUANTITIES},

    # -- sensitivity: studies/sensitivity.nc, the runs' quantities and the variants' shifts
    "variant": Entry(("variant",), "", "variant (baseline: the scene's ensemble)"),
    "variant_kind": Entry(("variant",), "", "what the variant changes"),
    "variant_description": Entry(("variant",), "", "the variant's settings"),
    "sensitivity:scene": Entry(("scene",), "", "scene the variants change"),
    "sensitivity:seed": Entry(("seed",), "1", "generator seed of the run"),
    "sensitivity:quantity": Entry(("quantity",), "", "quantity compared"),
    **{f"sensitivity:{q.name}": Entry(("variant", "scene", "seed"), q.units, q.long_name)
       for q in QUANTITIES + FIELD_QUANTITIES},
    "shift": Entry(("variant", "scene", "quantity"), "1",
                   "mean change from the baseline over the same seeds, in standard "
                   "deviations of the baseline ensemble"),
    "shift_se": Entry(("variant", "scene", "quantity"), "1", "standard error of the shift"),
    "settle_threshold": Entry(("variant", "scene"), "J", "settling kinetic-energy threshold"),
    "settle_energy": Entry(("variant", "scene"), "", "energy the settling judged"),

    # -- engines: studies/engines.nc, the runs' quantities per engine and their differences
    "engine": Entry(("engine",), "", "engine that ran the member (granular: this project's)"),
    "engine_run": Entry(("engine",), "", "how the engine ran: scheme, dt, MPI ranks, version"),
    "engines:scene": Entry(("scene",), "", "scene both engines ran"),
    "engines:seed": Entry(("seed",), "1", "generator seed of the run"),
    "engines:quantity": Entry(("quantity",), "", "quantity compared"),
    **{f"engines:{q.name}": Entry(("engine", "scene", "seed"), q.units, q.long_name)
       for q in QUANTITIES},
    "engines:difference": Entry(("engine", "scene", "quantity"), "1",
                        "mean paired difference from this project's engine over the same "
                        "seeds, in standard deviations of its ensemble"),
    "engines:difference_se": Entry(("engine", "scene", "quantity"), "1",
                           "standard error of the difference"),

    # -- wall_share: studies/wall_share.nc, the frictional table scenes over variants of the
    #    tangential law (contact.tangential) and their differences from this project's law
    "tangential": Entry(("tangential",), "",
                        "variant of the tangential law (granular: this project's, the "
                        "scene's own members)"),
    "tangential_law": Entry(("tangential",), "", "the variant's contact.tangential fields"),
    "wall_share:scene": Entry(("scene",), "", "scene the variants ran"),
    "wall_share:seed": Entry(("seed",), "1", "generator seed of the run"),
    "wall_share:quantity": Entry(("quantity",), "", "quantity compared"),
    **{f"wall_share:{q.name}": Entry(("tangential", "scene", "seed"), q.units, q.long_name)
       for q in QUANTITIES},
    "wall_share:difference": Entry(("tangential", "scene", "quantity"), "1",
                                   "mean paired difference from this project's law over the "
                                   "same seeds, in standard deviations of its ensemble"),
    "wall_share:difference_se": Entry(("tangential", "scene", "quantity"), "1",
                                      "standard error of the difference"),
    **{f"wall_share:paper_{q.name}": Entry(("scene",), q.units, f"paper: {q.long_name}")
       for q in QUANTITIES},

    # -- box_fit: studies/box_fit.nc, the members' quantities per box, the models over the
    #    box (per observable: a scene's quantity the paper gives) and the fitted box
    "box": Entry(("box",), "", "box of the members: Lx x Ly (m)"),
    "box_fit:scene": Entry(("scene",), "", "scene run in every box"),
    "box_fit:seed": Entry(("seed",), "1", "generator seed of the member"),
    "box_fit:quantity": Entry(("quantity",), "", "quantity fitted"),
    "quantity_b": Entry(("quantity_b",), "", "quantity fitted (second index)"),
    **{f"box_fit:{q.name}": Entry(("box", "scene", "seed"), q.units, q.long_name)
       for q in QUANTITIES},
    "box_lx": Entry(("box",), "m", "box side along x"),
    "box_ly": Entry(("box",), "m", "box side along y"),
    "box_area": Entry(("box",), "m2", "box floor area Lx Ly"),
    "box_aspect": Entry(("box",), "1", "box aspect Lx/Ly"),
    "box_today": Entry(("box",), "1", "1 for the scenes' own box (today's)"),
    "observable": Entry(("observable",), "", "scene:quantity fitted against the paper"),
    "observable_scene": Entry(("observable",), "", "scene of the observable"),
    "observable_quantity": Entry(("observable",), "", "quantity of the observable"),
    "box_fit:paper": Entry(("observable",), "1", "the paper's value (SI units of the quantity)"),
    "coefficient": Entry(("coefficient",), "",
                         "term of the model: intercept, ln(A/A_0), ln(a/a_0)"),
    "coefficient_b": Entry(("coefficient_b",), "", "term of the model (second index)"),
    "coefficient_value": Entry(("observable", "coefficient"), "1",
                               "least-squares coefficient of the members' model (SI units "
                               "of the quantity)"),
    "coefficient_cov": Entry(("observable", "coefficient", "coefficient_b"), "1",
                             "covariance of the coefficients"),
    "member_spread": Entry(("observable",), "1",
                           "standard deviation of the members about the model (one packing's "
                           "spread, SI units of the quantity)"),
    "model_dof": Entry(("observable",), "1", "degrees of freedom of the members' model"),
    "lack_of_fit": Entry(("observable",), "1",
                         "chi2 of the boxes' means about the model, in their standard errors"),
    "lack_of_fit_dof": Entry(("observable",), "1", "degrees of freedom of lack_of_fit"),
    "at": Entry(("at",), "", "box the models are evaluated at: today's or the fitted"),
    "prediction": Entry(("observable", "at"), "1", "the model's mean (SI units of the quantity)"),
    "prediction_se": Entry(("observable", "at"), "1", "standard error of the model's mean"),
    "spread_at": Entry(("observable", "at"), "1",
                       "s_k: one packing's spread and the model's error in quadrature"),
    "residual": Entry(("observable", "at"), "1", "(model - paper)/s_k"),
    "parameter": Entry(("parameter",), "", "fitted parameter: ln(A/A_0), ln(a/a_0)"),
    "parameter_b": Entry(("parameter_b",), "", "fitted parameter (second index)"),
    "fit_theta": Entry(("parameter",), "1", "the fitted box relative to today's"),
    "fit_cov": Entry(("parameter", "parameter_b"), "1",
                     "Gauss-Newton covariance of the fitted parameters"),
    "chi2_min": Entry((), "1", "chi2 of the observables at the fitted box"),
    "chi2_today": Entry((), "1", "chi2 of the observables at today's box"),
    "delta_chi2": Entry((), "1", "chi2 at today's box minus the least"),
    "fit_dof": Entry((), "1", "degrees of freedom of the fit: observables - 2"),
    "p_value": Entry((), "1", "chance of a chi2 at least chi2_min for fit_dof"),
    "scale_factor": Entry((), "1", "sqrt(max(1, chi2_min/fit_dof))"),
    "fitted_area": Entry((), "m2", "fitted box floor area"),
    "fitted_area_se": Entry((), "m2", "standard error of the fitted area"),
    "fitted_aspect": Entry((), "1", "fitted box aspect Lx/Ly"),
    "fitted_aspect_se": Entry((), "1", "standard error of the fitted aspect"),
    "fitted_lx": Entry((), "m", "fitted box side along x"),
    "fitted_lx_se": Entry((), "m", "standard error of the fitted Lx"),
    "fitted_ly": Entry((), "m", "fitted box side along y"),
    "fitted_ly_se": Entry((), "m", "standard error of the fitted Ly"),
    "inside_grid": Entry((), "1", "1 when the fitted box lies within the grid's areas and "
                                  "aspects"),
    "clear": Entry((), "1", "1 when the evidence for the fitted box is clear"),
    "verdict_reasons": Entry((), "", "why the evidence is not clear (empty when it is)"),
    "today_area": Entry((), "m2", "today's box floor area A_0"),
    "today_aspect": Entry((), "1", "today's box aspect a_0"),
    "map_area": Entry(("map_area",), "m2", "area of the chi2 map"),
    "map_aspect": Entry(("map_aspect",), "1", "aspect of the chi2 map"),
    "chi2_map": Entry(("map_area", "map_aspect"), "1", "chi2 of the observables over boxes"),
    "residual_correlation": Entry(("scene", "quantity", "quantity_b"), "1",
                                  "correlation of the members' residuals about the models"),

    # -- structure: a settled packing's structure (structure.nc beside settled.nc,
    #    granular.analysis.structure) and the structure study over the table's ensembles
    #    (its scalars stacked over scene and seed)
    "q6": Entry(("particle",), "1", "Steinhardt bond-orientational order q6 of the particle"),
    "neighbour_count": Entry(("particle",), "1", "neighbours of the particle (bonds of q6)"),
    "crystal_bonds": Entry(("particle",), "1",
                           "bonds of the particle with normalised q6 dot product above the "
                           "threshold"),
    "crystal_like": Entry(("particle",), "1", "1 where the particle is crystal-like"),
    "pair_contacts": Entry(("particle",), "1", "overlapping particle neighbours"),
    "wall_contacts": Entry(("particle",), "1", "walls the particle overlaps"),
    "interior": Entry(("particle",), "1",
                      "1 where the particle is two mean diameters or more from every wall, "
                      "the floor and the top"),
    "q6_global": Entry((), "1", "global Q6 over every bond (Steinhardt)"),
    "q6_interior": Entry((), "1", "global Q6 over the bonds of the interior particles"),
    "q6_mean": Entry((), "1", "mean of the particles' q6"),
    "crystal_fraction": Entry((), "1", "fraction of crystal-like particles"),
    "crystal_fraction_interior": Entry((), "1",
                                       "fraction of crystal-like particles in the interior"),
    "z_pairs": Entry((), "1", "coordination number: particle contacts per particle"),
    "z_walls": Entry((), "1", "coordination number with the wall contacts counted"),
    "z_mechanical": Entry((), "1", "coordination number of the non-rattlers, walls counted"),
    "rattler_fraction": Entry((), "1", "fraction of rattlers"),
    "neighbours_mean": Entry((), "1", "mean neighbours per particle (bonds of q6)"),
    "neighbour_cutoff": Entry((), "m", "neighbour distance of q6 (NaN: the contacts)"),
    "mean_diameter": Entry((), "m", "mean particle diameter"),
    "lateral_wall": Entry(("lateral_wall",), "", "lateral wall of the profile"),
    "wall_distance": Entry(("wall_distance",), "m", "distance of a centre from the wall"),
    "density_profile": Entry(("lateral_wall", "wall_distance"), "1",
                             "number density of centres over the packing's mean"),
    "first_peak": Entry(("lateral_wall",), "1", "contact layer's peak of the density profile"),
    "second_peak": Entry(("lateral_wall",), "1",
                         "second layer's peak of the density profile"),
    "layering": Entry(("lateral_wall",), "1",
                      "second peak minus the profile's least value before it"),
    "coverage": Entry(("lateral_wall",), "1",
                      "area of the wall covered by the discs of the particles touching it"),
    "structure:scene": Entry(("scene",), "", "scene of the ensemble"),
    "structure:seed": Entry(("seed",), "1", "generator seed of the member"),
    "structure:eq1_xx": Entry(("scene", "seed"), "Pa", "sigma_11 of Eq. 1 at the table's time"),
    "structure:eq1_yy": Entry(("scene", "seed"), "Pa", "sigma_22 of Eq. 1 at the table's time"),
    "structure:eq1_zz": Entry(("scene", "seed"), "Pa", "sigma_33 of Eq. 1 at the table's time"),
    "structure:solid_fraction": Entry(("scene", "seed"), "1", "solid fraction of the packing"),
    "lateral_pressure": Entry(("scene", "seed", "height_band"), "Pa",
                              "normal pressure on the lateral walls at the table's time, by "
                              "height of the contact points"),
    "height_band": Entry(("height_band",), "m", "lower edge of the band of contact heights"),
    "structure:mode": Entry(("scene", "seed"), "1",
                            "mode of the member's sigma_11 (0 the less compressive, 1 the "
                            "more) by the best split in two"),

    # -- janssen: studies/janssen/mu*.nc (the columns) and studies/janssen.nc (with the fits)
    "janssen:wall_friction": Entry(("column",), "1", "friction coefficient of the lateral walls"),
    "nominal_height": Entry(("column",), "1", "nominal fill height in units of the side D"),
    "janssen:n_particles": Entry(("column",), "1", "number of particles"),
    "filled_mass": Entry(("column",), "kg", "mass of the particles in the column"),
    "bottom_force": Entry(("column",), "N", "downward force of the particles on the bottom"),
    "lateral_force": Entry(("column",), "N",
                           "downward force of the particles on the four lateral walls"),
    "column_weight": Entry(("column",), "N", "weight of the particles in the column"),
    "bulk_density": Entry(("column",), "kg m-3",
                          "bulk density between 10 % and 80 % of the packing's height"),
    "fill_height": Entry(("column",), "m", "fill height: filled mass / (bulk density D^2)"),
    "top": Entry(("column",), "m", "height of the highest particle top"),
    "settle_time": Entry(("column",), "s", "settling time"),
    "mobilised_friction": Entry(("column",), "1", "tangential over mu_w times normal force, "
                                "summed over the lateral wall contacts"),
    "final_energy": Entry(("column",), "J", "translational kinetic energy when settled"),
    "bottom_force_lowered": Entry(("column",), "N", "downward force of the particles on the "
                                  "bottom while it is lowered (mean over the last part)"),
    "mobilised_friction_lowered": Entry(("column",), "1", "mobilised wall friction at the end "
                                        "of the lowering"),
    "fit_state": Entry(("fit",), "", "the columns fitted: as settled, or with the bottom "
                       "lowered (wall friction mobilised)"),
    "fit_wall_friction": Entry(("fit",), "1", "friction coefficient of the lateral walls"),
    "saturation_mass": Entry(("fit",), "kg", "Janssen's saturation mass rho_b D^2 lambda"),
    "saturation_mass_se": Entry(("fit",), "kg", "standard error of the saturation mass"),
    "janssen_length": Entry(("fit",), "m", "Janssen's length lambda = D/(4 mu_w K)"),
    "janssen_length_se": Entry(("fit",), "m", "standard error of Janssen's length"),
    "k_ratio": Entry(("fit",), "1", "Janssen's ratio K of horizontal to vertical stress"),
    "k_ratio_se": Entry(("fit",), "1", "standard error of K"),
    "fit_misfit": Entry(("fit",), "1", "largest relative misfit of an apparent mass"),
    "fit_bulk_density": Entry(("fit",), "kg m-3", "mean bulk density of the fitted columns"),
    "fit_mobilised_friction": Entry(("fit",), "1",
                                    "mean mobilised wall friction of the fitted columns"),

    # -- paraview: point arrays of a particles .vtp that no dataset has (radius, velocity,
    #    angular_velocity and mass as in the state)
    "force_sum": Entry(("particle",), "N",
                       "sum of the contact force magnitudes |F_ij| over particle contacts"),
}
"""name (or ``section:name``) -> :class:`Entry`."""

ANALYTIC_ROWS = ("case", "quantity", "scheme", "dt_fraction", "dt", "value", "exact", "error",
                 "run_time", "cpu_time", "bound_fraction", "stable")
"""The variables of a row of the error-against-run-time study (section ``analytic``), in
file order."""

ANALYTIC_FITS = ("fit_case", "fit_quantity", "fit_scheme", "order", "order_points",
                 "error_at_default", "fraction_within_target", "fraction_from_fit",
                 "largest_stable_fraction", "exact_to_roundoff")
"""The variables of a fit of that study's summary, in file order."""

STABILITY_FIELDS = (
    "group", "description", "n_particles", "duration", "dt_auto", "dt_bound", "dt_forced",
    "forced_factor", "forced_stable_factors", "auto_outcome", "auto_stable", "auto_message",
    "auto_time", "auto_run_time", "max_overlap", "expected_overlap", "energy_scale",
    "energy_growth", "energy_change", "wall_work", "guard_growth", "refused", "refusal_message",
    "names_bound", "forced_stopped", "forced_guard", "forced_time", "forced_max_overlap",
    "forced_message", "output_written", "output_finite", "lastgood_written", "lastgood_finite")
"""The variables of a record of the stability suite (section ``stability``), in file order."""


def entry(name, dataset=None):
    """The :class:`Entry` of variable ``name`` in section ``dataset``: ``dataset:name`` where
    the table has it, else ``name``."""
    if dataset is not None and f"{dataset}:{name}" in VARIABLES:
        return VARIABLES[f"{dataset}:{name}"]
    if name in VARIABLES:
        return VARIABLES[name]
    raise KeyError(f"no variable {name!r} in the table of granular.io.variables"
                   + (f" (section {dataset!r})" if dataset else ""))


def attributes(name, dataset=None, **fields):
    """The attributes ``units`` (left out for text) and ``long_name`` of a variable; ``fields``
    fill the long name's template."""
    e = entry(name, dataset)
    long_name = e.long_name.format(**fields)
    return {"units": e.units, "long_name": long_name} if e.units else {"long_name": long_name}


def variable(name, data, dims=None, dataset=None, **fields):
    """An ``xarray.Variable`` of ``data`` with the table's dims (or ``dims``) and attributes."""
    return xr.Variable(entry(name, dataset).dims if dims is None else dims, np.asarray(data),
                       attributes(name, dataset, **fields))


def variables(dataset, data):
    """``{name: variable(name, values, dataset=dataset)}`` for the items of ``data``."""
    return {name: variable(name, values, dataset=dataset) for name, values in data.items()}
