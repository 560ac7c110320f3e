# yaml-language-server: $schema=genome.schema.json
schema_version: 2
name: blob
description: >
  A homogeneous 3D swarm growing from one cell to 600 cells by random division,
  then settling into a quasi-regular mesh (paper Fig. 3a).
dimensions: 3
expect:
  seeds: 1
  checks: [{name: grows to 600 cells, kind: cells, min: 600, max: 600}]
development:
  limits: {max_steps: 3000, max_cells: 600, settle_speed: 0.001}
  modules:
    body:
      sa: {p: 0.05}
