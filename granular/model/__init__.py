"""What a run is: scenes and their parameters, before anything is simulated. The bottom layer:
it imports nothing else of the package.

- :mod:`granular.model.scene`     validated scene parameters (schema ``scene.schema.yaml``),
  the wall labels and their normals
- :mod:`granular.model.generate`  the paper's grid generation, hand-placed particles
- :mod:`granular.model.sweep`     the cases of a friction x particle-count sweep
- :mod:`granular.model.materials` the contact law's coefficients of a particle pair and of each
  wall (effective moduli of two materials)
- :mod:`granular.model.timestep`  contact periods, ``dt: auto`` and the stability bound
- :mod:`granular.model.memory`    a run's memory estimate; a scene too large is refused
- :mod:`granular.model.mapping`   the deep merge of nested mappings
"""
