# yaml-language-server: $schema=genome.schema.json
schema_version: 2
name: gradients
description: >
  The blob of Fig. 3a with six self-placing gradient sources (W, E), (N, S),
  (F, B): hop counters spread over the links as the swarm grows (Fig. 3b).
dimensions: 3
expect:
  seeds: 1
  checks: [{name: grows to 600 cells, kind: cells, min: 600, max: 600}]
development:
  limits: {max_steps: 3000, max_cells: 600, settle_speed: 0.001}
  modules:
    body:
      sa: {p: 0.05}
      behaviours:
        gradients: {links: all, compute: always}
