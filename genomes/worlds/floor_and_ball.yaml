# An environment for `morphogen run GENOME --environment genomes/worlds/floor_and_ball.yaml`:
# what a genome's plugins.environment holds (see docs/model.md, "Development in an
# environment"). A floor 2 below the first cell and a ball beside it.
obstacles:
  - {kind: plane, point: [0, 0, -2], normal: [0, 0, 1]}
  - {kind: sphere, centre: [3.5, 0, 0], radius: 2}
stiffness: 5.0
margin: 0.5
