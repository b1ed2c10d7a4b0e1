$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  The workflow's config. Scene mappings (`base`, each scene's `scene`, each sweep's `scene`)
  are validated by granular's own scene schema (granular/model/scene.schema.yaml) when the
  workflow starts, before any job runs.
type: object
additionalProperties: false
definitions:
  outputs:
    type: array
    items:
      enum: [initial, settled, compaction, spheres, field, figures, vtp]
    uniqueItems: true
properties:
  results:
    type: string
    default: results
    description: folder of all outputs
  mpi_launcher:
    type: string
    default: auto
    description: how a LAMMPS job on several ranks starts them, a command taking -n K (srun --mpi=pmi2, mpiexec); auto is srun --mpi=pmi2 inside a SLURM allocation, else the mpich wheel's mpiexec (granular.lammps.runs.launcher_command)
  base:
    type: object
    default: {}
    description: a scene mapping shared by all scenes and sweeps
  scenes:
    type: object
    description: scene name -> its overrides of the base scene and its wanted outputs
    propertyNames:
      pattern: "^[A-Za-z0-9_.-]+$"
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        scene:
          type: object
          default: {}
          description: overrides of the base scene
        outputs:
          $ref: "#/definitions/outputs"
          default: [figures, vtp]
          description: what the scene produces
        reference:
          type: [string, "null"]
          default: null
          description: the paper's case (workflow/data/paper_values.yaml) to compare with
        seeds:
          type: integer
          minimum: 1
          maximum: 1000
          default: 1
          description: >-
            realisations of the scene: its own generator seed and the next seeds - 1 ones
            (results/ensembles/{scene}/s{seed}); the paper's table reports their spread
        import:
          type: [object, "null"]
          default: null
          additionalProperties: false
          required: [kind, atoms, pairs]
          description: >-
            the scene's settled state (and compaction) from another code's dumps instead of
            simulating it (granular import; docs/lammps.md); its scene gives the box and the law
          properties:
            kind: {enum: [lammps, liggghts], description: the code that wrote the dumps}
            atoms: {type: string, description: the settled state's atom dump (a path, relative to the working folder)}
            pairs: {type: string, description: the settled state's pair dump}
            dt: {type: [number, "null"], exclusiveMinimum: 0, description: time step (s) of dumps without ITEM TIME (default none)}
            series:
              type: [object, "null"]
              additionalProperties: false
              required: [atoms, pairs]
              description: a compaction as a series of dumps (quoted globs), for the compaction's outputs
              properties:
                atoms: {type: string}
                pairs: {type: string}
  sweeps:
    type: object
    default: {}
    description: sweep name -> the grid of friction, count and seeds
    propertyNames:
      pattern: "^[A-Za-z0-9_.-]+$"
    additionalProperties:
      type: object
      additionalProperties: false
      required: [friction, count]
      properties:
        friction:
          type: array
          minItems: 1
          items: {type: number, minimum: 0}
          description: friction coefficients mu (>= 0)
        count:
          type: array
          minItems: 1
          items: {type: integer, minimum: 1, maximum: 50000000}
          description: particle counts N
        seeds:
          type: array
          minItems: 1
          items: {type: integer, minimum: 0}
          default: [1]
          description: generator seeds (several give the spread)
        keep_radii:
          type: boolean
          default: false
          description: keep the base radii when N changes (else scale by (N_base/N)^(1/3))
        scene:
          type: object
          default: {}
          description: overrides of the base scene for every case
  run:
    type: array
    items: {type: string}
    default: []
    description: names of the scenes (keys of `scenes`) this run produces
  run_sweeps:
    type: array
    items: {type: string}
    default: []
    description: names of the sweeps (keys of `sweeps`) this run produces
  analysis:
    type: object
    additionalProperties: false
    default: {}
    properties:
      spheres:
        type: object
        additionalProperties: false
        default: {}
        properties:
          state:
            enum: [settled, compaction]
            default: settled
            description: the state the spheres measure (the paper's Figs. 9-10 use the settled one)
          spacing:
            type: number
            exclusiveMinimum: 0
            default: 0.1
            description: lattice spacing of the representative spheres (m)
          radius:
            type: number
            exclusiveMinimum: 0
            default: 0.15
            description: radius of each representative sphere (m)
      field:
        type: object
        additionalProperties: false
        default: {}
        properties:
          spacing:
            type: number
            exclusiveMinimum: 0
            default: 0.02
            description: spacing of the interpolation grid (m)
  studies:
    type: object
    default: {}
    additionalProperties: false
    description: the error-versus-run-time study, the stability suite, the sensitivity, engines, structure, box-fit and Janssen studies (workflow/rules/studies.smk)
    properties:
      enabled: {type: boolean, default: true, description: run the studies}
      analytic:
        type: object
        default: {}
        additionalProperties: false
        properties:
          repeat: {type: integer, minimum: 1, default: 3, description: timing repetitions of each analytic run}
      compaction:
        type: object
        default: {}
        additionalProperties: false
        properties:
          scenes: {type: [array, "null"], items: {type: string}, default: null, description: scenes whose compaction is timed (null = the table's scenes)}
          duration: {type: number, exclusiveMinimum: 0, default: 0.2, description: compaction time of each timed run (s; the paper's is 1 s)}
      stability:
        type: object
        default: {}
        additionalProperties: false
        properties:
          duration: {type: number, exclusiveMinimum: 0, default: 0.5, description: simulated time of each stability case (s)}
      sensitivity:
        type: object
        default: {}
        additionalProperties: false
        description: how the table moves with the inputs the paper leaves open (results/studies/sensitivity.*)
        properties:
          enabled: {type: boolean, default: true, description: run the sensitivity study}
          scenes: {type: [array, "null"], items: {type: string}, default: null, description: scenes it varies (null = the table's scenes)}
          seeds: {type: integer, minimum: 2, default: 4, description: the first seeds of each scene's ensemble that each variant runs}
          variants:
            type: array
            default: []
            description: variants of the scenes, each compared with the scene's ensemble
            items:
              type: object
              additionalProperties: false
              required: [name, scene]
              properties:
                name: {type: string, pattern: "^[A-Za-z0-9_.-]+$", description: the variant's name (a folder name)}
                scene: {type: object, description: overrides of the scene (granular/model/scene.schema.yaml)}
          sphere_radii:
            type: array
            default: []
            items: {type: number, exclusiveMinimum: 0}
            description: representative-sphere radii (m) compared with analysis.spheres.radius on the field
      engines:
        type: object
        default: {}
        additionalProperties: false
        description: the table scenes on both engines, this project's and LAMMPS (results/studies/engines.*)
        properties:
          enabled: {type: boolean, default: true, description: run the engines study}
          scenes: {type: [array, "null"], items: {type: string}, default: null, description: scenes both engines run (null = the table's scenes)}
          seeds: {type: integer, minimum: 2, default: 4, description: the first seeds of each scene that each engine runs}
          dt: {type: number, exclusiveMinimum: 0, default: 1.0e-4, description: the explicit velocity-Verlet time step of every member (s)}
          ranks:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: integer, minimum: 1}
            default: [1]
            description: the MPI rank counts LAMMPS runs the members on (each a column of the study)
      wall_share:
        type: object
        default: {}
        additionalProperties: false
        description: the frictional table scenes over variants of the tangential law, what sets the lateral walls' share of the weight (results/studies/wall_share.*)
        properties:
          enabled: {type: boolean, default: true, description: run the wall-share study}
          scenes: {type: [array, "null"], items: {type: string}, default: null, description: scenes the variants run (null = the table's scenes with friction)}
          seeds: {type: integer, minimum: 2, default: 4, description: the first seeds of each scene's ensemble that each variant runs}
          variants:
            type: object
            default: {lammps: lammps, liggghts: liggghts, yade: yade, kt_ratio_0.286: {stiffness: ratio, stiffness_ratio: 0.2857142857142857}}
            propertyNames: {pattern: "^[A-Za-z0-9_.-]+$"}
            additionalProperties: {type: [string, object]}
            description: "name (a folder name) -> its contact.tangential: a preset or a mapping (granular/model/scene.schema.yaml)"
      structure:
        type: object
        default: {}
        additionalProperties: false
        description: the structure of the table's settled packings beside their stresses (results/studies/structure.*)
        properties:
          enabled: {type: boolean, default: true, description: run the structure study}
      box_fit:
        type: object
        default: {}
        additionalProperties: false
        description: the box the paper used, fitted over a grid of boxes (results/studies/box_fit.*; docs/physics.md, "The box")
        properties:
          enabled: {type: boolean, default: true, description: run the box fit}
          scenes: {type: [array, "null"], items: {type: string}, default: null, description: scenes run in every box, each with the paper's case (null = the table's scenes); they share today's box}
          seeds: {type: integer, minimum: 2, default: 4, description: the first seeds of each scene that each box runs (today's box is the scenes' whole ensembles)}
          boxes:
            type: array
            minItems: 2
            items:
              type: array
              minItems: 2
              maxItems: 2
              items: {type: number, exclusiveMinimum: 0}
            # areas 0.40 and 0.44 m2 at today's aspect 7/6; aspects 4/3, 1 and 6/7 at 0.42 m2
            # (the last two the sensitivity study's boxes, made once for both); 0.64 x 0.64 m
            default: [[0.683, 0.586], [0.717, 0.614], [0.748, 0.561], [0.648, 0.648], [0.6, 0.7], [0.64, 0.64]]
            description: the boxes [Lx, Ly] (m) besides the scenes' own, varying both the area and the aspect Lx/Ly
          quantities:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [vertical_strain, eq1_xx, eq1_yy, eq1_zz, eq1_xy, eq1_xz, eq1_yz, lateral_weight_fraction]}
            default: [vertical_strain, eq1_xx, eq1_yy, eq1_zz, lateral_weight_fraction]
            description: the table quantities fitted against the paper's values (at t = 1 s of compaction), in each scene where the paper gives one
      janssen:
        type: object
        default: {}
        additionalProperties: false
        description: Janssen's columns, a validation of walls of their own friction (results/studies/janssen.*)
        properties:
          enabled: {type: boolean, default: true, description: run the Janssen study}
          side: {type: number, exclusiveMinimum: 0, default: 0.4, description: side D of the square columns (m)}
          heights:
            type: array
            minItems: 2
            uniqueItems: true
            items: {type: number, exclusiveMinimum: 0}
            default: [1, 2, 4, 6, 8]
            description: nominal fill heights in units of D (at least 2)
          wall_friction:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: number, exclusiveMinimum: 0}
            default: [0.1, 0.3, 0.5]
            description: friction coefficients of the lateral walls, one job each
          particle_friction: {type: number, minimum: 0, default: 0.5, description: the particles' (and the floor's) friction coefficient}
          seed: {type: integer, minimum: 0, default: 1, description: generator seed of every column}
          max_time: {type: number, exclusiveMinimum: 0, default: 20.0, description: longest settling time of a column (s)}
      deep_column:
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled: {type: boolean, default: true, description: run the deep-column case}
          count: {type: integer, minimum: 1, default: 20000, description: particles of the deep column}
          duration: {type: number, exclusiveMinimum: 0, default: 1.0, description: settling time of the deep column (s)}
required: [scenes]
