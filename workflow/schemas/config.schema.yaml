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
required: [scenes, run]
