# JSON Schema (Draft 2020-12) for a granular DEM scene, written in YAML.
# Read by granular/model/scene.py (which also fills the `default:` values and runs the
# physical cross-checks that a schema cannot express) and by the Snakemake workflow.
# Every `description` is phrased as the rule, because scene.py quotes it in
# error messages. All quantities are SI: m, kg, s (m/s, m/s^2, Pa, kg/m^3, J, 1/s).
# Defaults are the frictionless scene of Balevicius & Markauskas (2007).
$schema: https://json-schema.org/draft/2020-12/schema
title: granular DEM scene
description: a scene must be a mapping with the sections name, particles, material, contact, box, wall_material, gravity, integrator, settle, compact, guard, checkpoint, engine
type: object
additionalProperties: false

$defs:
  vec3:
    type: array
    minItems: 3
    maxItems: 3
    items: {type: number}
  rows3:
    type: array
    items: {$ref: "#/$defs/vec3"}
  wall_label:
    enum: [x_min, x_max, y_min, y_max, z_min, z_max]
    default: null
  tangential_preset:
    description: a tangential preset must be granular (this project's law), lammps (LAMMPS' tangential mindlin), liggghts (LIGGGHTS' tangential_model history) or yade (YADE's Law2_ScGeom_ViscElPhys_Basic)
    enum: [granular, lammps, liggghts, yade]

properties:
  name:
    description: the scene name must be a non-empty string of letters, digits, '_', '.' and '-' (it is used in file names)
    type: string
    pattern: "^[A-Za-z0-9_.-]+$"
    default: scene

  particles:
    description: the particles section must be a mapping
    type: object
    additionalProperties: false
    default: {}
    properties:
      count:
        description: the number of generated particles must be an integer in [1, 50000000]
        type: integer
        minimum: 1
        maximum: 50000000
        default: 1980
      radius_min:
        description: the smallest generated radius (m) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 0.030
      radius_max:
        description: the largest generated radius (m) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 0.035
      total_mass:
        description: the total particle mass (kg) must be a number > 0, or null for no mass scaling
        type: [number, "null"]
        exclusiveMinimum: 0
        default: 143.7
      cell_size:
        description: the generation grid cell size (m) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 0.1
      max_speed:
        description: the largest initial speed (m/s) must be a number >= 0
        type: number
        minimum: 0
        default: 0.3
      seed:
        description: the random seed must be an integer >= 0
        type: integer
        minimum: 0
        default: 1
      explicit:
        description: explicit particles must be null or a mapping with position, radius and optionally velocity, angular_velocity, overlap_tolerance
        type: [object, "null"]
        additionalProperties: false
        required: [position, radius]
        default: null
        properties:
          position:
            description: particle centres (m) must be a non-empty list of [x, y, z] rows of numbers
            $ref: "#/$defs/rows3"
            minItems: 1
          velocity:
            description: particle velocities (m/s) must be a list of [vx, vy, vz] rows of numbers, one per particle
            $ref: "#/$defs/rows3"
          angular_velocity:
            description: particle angular velocities (rad/s) must be a list of [wx, wy, wz] rows of numbers, one per particle
            $ref: "#/$defs/rows3"
          radius:
            description: particle radii (m) must be a number > 0 or a non-empty list of numbers > 0, one per particle
            anyOf:
              - {type: number, exclusiveMinimum: 0}
              - {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0}}
          overlap_tolerance:
            description: the allowed initial overlap, as a fraction of the smaller radius, must be a number >= 0
            type: number
            minimum: 0
            default: 1.0e-9

  material:
    description: the material section must be a mapping
    type: object
    additionalProperties: false
    default: {}
    properties:
      density:
        description: the density (kg/m^3) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 500.0
      youngs_modulus:
        description: Young's modulus (Pa) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 3.0e+5
      poisson_ratio:
        description: Poisson's ratio must lie in (-1, 0.5)
        type: number
        exclusiveMinimum: -1
        exclusiveMaximum: 0.5
        default: 0.30
      shear_modulus:
        description: the shear modulus (Pa) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 1.1e+5

  contact:
    description: the contact section must be a mapping
    type: object
    additionalProperties: false
    default: {}
    properties:
      alpha:
        description: the contact exponent alpha must be 1 (Hooke) or 1.5 (Hertz)
        type: number
        enum: [1, 1.5]
        default: 1
      friction:
        description: the friction coefficient must be a number >= 0
        type: number
        minimum: 0
        default: 0.0
      damping_normal:
        description: the normal damping gamma_n (1/s) must be a number >= 0
        type: number
        minimum: 0
        default: 60.0
      damping_tangential:
        description: the tangential damping gamma_t (1/s) must be a number >= 0
        type: number
        minimum: 0
        default: 10.0
      tangential:
        # the variants of the tangential law (docs/physics.md, "Tangential law variants"); a
        # preset expands into the fields, and fields given beside a preset override it. The
        # default (granular, this project's law) is left out of the stages' parameters, so
        # that dataset ids made before the key existed stay (granular.pipeline.params)
        description: the tangential law must be a preset (granular, lammps, liggghts, yade) or a mapping of preset, cap, dashpot_in_cap, history, rescale, stiffness, stiffness_ratio
        default: granular
        anyOf:
          - $ref: "#/$defs/tangential_preset"
          - type: object
            additionalProperties: false
            properties:
              preset:
                description: a tangential preset must be granular, lammps, liggghts or yade
                $ref: "#/$defs/tangential_preset"
              cap:
                description: the Coulomb cap's normal force must be total (|F_n^e + F_n^v|), elastic (|F_n^e|) or repulsive (max(F_n^e + F_n^v, 0))
                enum: [total, elastic, repulsive]
              dashpot_in_cap:
                description: dashpot_in_cap must be true (the spring + dashpot sum is capped) or false (the spring alone is compared with the cap; the dashpot acts only while sticking)
                type: boolean
              history:
                description: the history's turn into the tangent plane must be rotate_keep_length (projected, its length kept, then advanced) or project (advanced, then projected)
                enum: [rotate_keep_length, project]
              rescale:
                description: the history while sliding must be rescaled so that the spring alone is at the cap (spring) or so that spring + dashpot are (total)
                enum: [spring, total]
              stiffness:
                description: the tangential stiffness must be mindlin (k_t = kt sqrt(R_ij h) from the shear modulus) or ratio (k_t = stiffness_ratio times the normal secant stiffness F_n^e/h)
                enum: [mindlin, ratio]
              stiffness_ratio:
                description: the ratio k_t/k_n must be a number > 0 (with stiffness ratio), or null
                type: [number, "null"]
                exclusiveMinimum: 0

  box:
    description: the box section must be a mapping
    type: object
    additionalProperties: false
    default: {}
    properties:
      lower:
        description: the lower box corner (m) must be a list of 3 numbers or nulls (null = unbounded)
        type: array
        minItems: 3
        maxItems: 3
        items: {type: [number, "null"]}
        default: [0.0, 0.0, 0.0]
      upper:
        description: the upper box corner (m) must be a list of 3 numbers or nulls (null = unbounded)
        type: array
        minItems: 3
        maxItems: 3
        items: {type: [number, "null"]}
        default: [0.7, 0.6, null]
      walls:
        description: walls must be a list of distinct labels from x_min, x_max, y_min, y_max, z_min, z_max (may be empty)
        type: array
        uniqueItems: true
        items: {$ref: "#/$defs/wall_label"}
        default: [x_min, x_max, y_min, y_max, z_min]

  wall_material:
    description: the wall material section must be a mapping (all keys null keeps the walls of the particles' own material, the paper's choice)
    type: object
    additionalProperties: false
    default: {}
    # null leaves a key to the level above: a wall's own entry to wall_material, wall_material
    # to the particles' material and contact sections
    properties:
      youngs_modulus: &wall_youngs_modulus
        description: the wall's Young's modulus (Pa) must be a number > 0, or null for the particles' (material.youngs_modulus)
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
      poisson_ratio: &wall_poisson_ratio
        description: the wall's Poisson's ratio must lie in (-1, 0.5), or be null for the particles' (material.poisson_ratio)
        type: [number, "null"]
        exclusiveMinimum: -1
        exclusiveMaximum: 0.5
        default: null
      shear_modulus: &wall_shear_modulus
        description: the wall's shear modulus (Pa) must be a number > 0, or null for the particles' (material.shear_modulus)
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
      friction: &wall_friction
        description: the particle-wall friction coefficient must be a number >= 0, or null for the particles' (contact.friction)
        type: [number, "null"]
        minimum: 0
        default: null
      damping_normal: &wall_damping_normal
        description: the particle-wall normal damping gamma_n (1/s) must be a number >= 0, or null for the particles' (contact.damping_normal)
        type: [number, "null"]
        minimum: 0
        default: null
      damping_tangential: &wall_damping_tangential
        description: the particle-wall tangential damping gamma_t (1/s) must be a number >= 0, or null for the particles' (contact.damping_tangential)
        type: [number, "null"]
        minimum: 0
        default: null
      rigid:
        description: rigid must be true (walls that do not deform, adding 0 to the effective moduli's sums) or false
        type: boolean
        default: false
      per_wall:
        description: per_wall must be a mapping from wall labels (x_min, x_max, y_min, y_max, z_min, z_max) to a wall's own material
        type: object
        additionalProperties: false
        default: {}
        properties:
          x_min: &wall_override
            description: a wall's own material must be null or a mapping of youngs_modulus, poisson_ratio, shear_modulus, friction, damping_normal, damping_tangential, rigid
            type: [object, "null"]
            additionalProperties: false
            default: null
            properties:
              youngs_modulus: *wall_youngs_modulus
              poisson_ratio: *wall_poisson_ratio
              shear_modulus: *wall_shear_modulus
              friction: *wall_friction
              damping_normal: *wall_damping_normal
              damping_tangential: *wall_damping_tangential
              rigid:
                description: a wall's rigid must be true, false, or null for wall_material.rigid
                type: [boolean, "null"]
                default: null
          x_max: *wall_override
          y_min: *wall_override
          y_max: *wall_override
          z_min: *wall_override
          z_max: *wall_override

  gravity:
    description: gravity (m/s^2) must be a list of 3 finite numbers
    $ref: "#/$defs/vec3"
    default: [0.0, 0.0, -9.81]

  integrator:
    description: the integrator section must be a mapping
    type: object
    additionalProperties: false
    default: {}
    properties:
      scheme:
        description: the integration scheme must be gear5 or verlet
        enum: [gear5, verlet]
        default: gear5
      dt:
        description: the time step dt (s) must be "auto" or a number > 0
        anyOf:
          - {const: auto}
          - {type: number, exclusiveMinimum: 0}
        default: auto
      dt_fraction:
        description: dt_fraction (auto dt as a fraction of the shortest contact period) must lie in (0, 1], or be null for the scheme's default (gear5 0.04, verlet 0.01)
        type: [number, "null"]
        exclusiveMinimum: 0
        maximum: 1
        default: null
      max_impact_velocity:
        description: the largest impact velocity (m/s) must be a number > 0, or null to let the engine estimate it
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
      skin:
        description: the Verlet-list skin (m) must be a number > 0, or null for the engine default
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null

  settle:
    description: the settle section must be a mapping
    type: object
    additionalProperties: false
    default: {}
    properties:
      kinetic_energy_threshold:
        description: the settling kinetic energy threshold (J) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 1.0e-3
      energy:
        description: >-
          the settling energy must be total (translation + rotation) or translational (as
          LIGGGHTS' compute ke; a caged particle spinning about its contact normals keeps its
          rotational energy, since no torque damps that spin)
        enum: [total, translational]
        default: total
      window:
        description: the settling window (s) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 0.5
      max_time:
        description: the longest settling time (s) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 30.0
      sample_interval:
        description: the settling sample interval (s) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 0.01
      snapshot_times:
        description: snapshot times (s) must be a list of numbers >= 0
        type: array
        items: {type: number, minimum: 0}
        default: [1.0]

  compact:
    description: the compact section must be a mapping
    type: object
    additionalProperties: false
    default: {}
    properties:
      wall:
        description: the compacting wall must be one of x_min, x_max, y_min, y_max, z_min, z_max
        $ref: "#/$defs/wall_label"
        default: z_max
      velocity:
        description: the compacting wall velocity (m/s, along its axis) must be a finite number
        type: number
        default: -0.01
      duration:
        description: the compaction duration (s) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 1.0
      sample_interval:
        description: the compaction sample interval (s) must be a number > 0
        type: number
        exclusiveMinimum: 0
        default: 0.01

  guard:
    description: the guard section must be a mapping
    type: object
    additionalProperties: false
    default: {}
    properties:
      max_overlap_fraction:
        description: the largest overlap, as a fraction of the smaller radius, must lie in (0, 2)
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 2
        default: 1.5
      max_energy_jump:
        description: the largest rise of the mechanical energy less the moving walls' work, as a fraction of the largest kinetic + elastic energy, must be a number > 0, or null for no energy guard
        type: [number, "null"]
        exclusiveMinimum: 0
        default: 0.1

  checkpoint:
    description: the checkpoint section must be a mapping
    type: object
    additionalProperties: false
    default: {}
    properties:
      interval:
        description: the checkpoint interval (s of simulated time) must be a number > 0, or null for none
        type: [number, "null"]
        exclusiveMinimum: 0
        default: 1.0

  engine:
    description: the engine section must be a mapping
    type: object
    additionalProperties: false
    default: {}
    properties:
      name:
        description: the engine must be granular (this project's) or lammps (LAMMPS through its Python module, under MPI; integrator.scheme verlet)
        enum: [granular, lammps]
        default: granular
      ranks:
        description: the MPI ranks of a lammps run must be an integer >= 1, or null to take the job's threads
        type: [integer, "null"]
        minimum: 1
        default: null
      stiffness_tolerance:
        description: the largest relative error of a Hooke pair stiffness that LAMMPS' per-type coefficients may make (radii binned into atom types) must lie in (0, 0.1]
        type: number
        exclusiveMinimum: 0
        maximum: 0.1
        default: 1.0e-3
      wall_stiffness_tolerance:
        description: the largest relative error of a Hooke wall stiffness that LAMMPS' per-group wall fixes may make (radii binned into groups, which LAMMPS limits) must lie in (0, 0.1]
        type: number
        exclusiveMinimum: 0
        maximum: 0.1
        default: 1.0e-2
