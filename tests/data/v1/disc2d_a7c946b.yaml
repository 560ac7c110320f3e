# yaml-language-server: $schema=genome.schema.json
name: disc2d
description: >
  A homogeneous 2D swarm growing from one cell to a disc of 300 cells,
  the planar counterpart of blob (same code, dimensions: 2).
dimensions: 2
run:
  max_steps: 3000
  max_cells: 300
  settle_speed: 0.001
numerics:
  method: euler
  dt: 0.1
  skin: 0.2
expect:
  seeds: 1
  checks:
    - {name: grows to 300 cells, kind: cells, min: 300, max: 300}
modules:
  disc:
    sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.05, delta: 0.5, k: 1.0, gamma: 1.0}
    division: {kind: random}
