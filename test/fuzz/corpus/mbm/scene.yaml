name: scene
world:
  collision_objects:
    - id: table
      pose: {position: [0.5, 0, 0], orientation: [0, 0, 0, 1]}
      primitives:
        - type: box
          dimensions: [0.6, 1.0, 0.05]
        - type: cylinder
          dimensions: [0.3, 0.04]
      primitive_poses:
        - position: [0, 0, 0.3]
          orientation: [0, 0, 0, 1]
        - position: [0.1, 0.2, 0.45]
          orientation: [0, 0.7071068, 0, 0.7071068]
    - id: ball
      primitives:
        - type: sphere
          dimensions: [0.05]
      primitive_poses:
        - position: [0.4, -0.3, 0.6]
          orientation: [0, 0, 0, 1]
