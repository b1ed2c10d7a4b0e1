$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  The workflow's config. Scenes themselves are validated by granular's scene schema
  (granular/schemas/scene.schema.yaml) when the workflow starts.
type: object
additionalProperties: false
properties:
  results:
    type: string
    default: results
    description: folder of all outputs
  base:
    type: object
    default: {}
    description: a scene mapping shared by all scenes
  scenes:
    type: object
    minProperties: 1
    description: scene name -> overrides of the base scene
    propertyNames:
      pattern: "^[A-Za-z0-9_.-]+$"
    additionalProperties:
      type: [object, "null"]
  run:
    type: array
    minItems: 1
    items: {type: string}
    description: names of the scenes (keys of `scenes`) this run produces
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
            default: 0.1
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
required: [scenes, run]
