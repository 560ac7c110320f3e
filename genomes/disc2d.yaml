# yaml-language-server: $schema=genome.schema.json
schema_version: 2
name: disc2d
description: >
  A homogeneous 2D swarm growing from one cell to a disc of 300 cells,
  the planar counterpart of blob (same code, dimensions: 2).
dimensions: 2
expect:
  seeds: 1
  checks: [{name: grows to 300 cells, kind: cells, min: 300, max: 300}]
development:
  limits: {max_steps: 3000, max_cells: 300, settle_speed: 0.001}
  modules:
    disc:
      sa: {p: 0.05}
