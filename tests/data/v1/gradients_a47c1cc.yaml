# yaml-language-server: $schema=genome.schema.json
name: gradients
description: >
  The blob of Fig. 3a with six self-placing gradient sources (W, E), (N, S),
  (F, B): hop counters spread over the links as the swarm grows (Fig. 3b).
dimensions: 3
run:
  max_steps: 3000
  max_cells: 600
  settle_speed: 0.001
numerics:
  method: euler
  dt: 0.1
  skin: 0.2
modules:
  body:
    sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.05, delta: 0.5, k: 1.0, gamma: 1.0}
    division: {kind: random}
    behaviours:
      gradients: {hops_per_step: 1, links: all, compute: always}
