# yaml-language-server: $schema=genome.schema.json
name: blob
description: >
  A homogeneous 3D swarm growing from one cell to 600 cells by random division,
  then settling into a quasi-regular mesh (paper Fig. 3a).
dimensions: 3
run:
  max_steps: 3000
  max_cells: 600
  settle_speed: 0.001
numerics:
  method: euler
  dt: 0.1
  skin: 0.2
expect:
  seeds: 1
  checks:
    - {name: grows to 600 cells, kind: cells, min: 600, max: 600}
modules:
  body:
    sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.05, delta: 0.5, k: 1.0, gamma: 1.0}
    division: {kind: random}
