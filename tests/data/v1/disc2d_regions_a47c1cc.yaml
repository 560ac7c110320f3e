# yaml-language-server: $schema=genome.schema.json
name: disc2d_regions
description: >
  The 2D disc with two pairs of self-placing sources (W, E) and (N, S) and a
  GRN painting four quadrants split by the W-E equatorial band (Fig. 3b-c, 2D).
dimensions: 2
run:
  max_steps: 3000
  max_cells: 300
  settle_speed: 0.001
numerics:
  method: euler
  dt: 0.1
  skin: 0.2
modules:
  disc:
    sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.05, delta: 0.5, k: 1.0, gamma: 1.0}
    division: {kind: random}
    behaviours:
      gradients: {links: all}
      grn:
        segmentation:
          - {name: west, weights: {W: -1, E: 1}, threshold: 1.5}   # g_E - g_W >= 2
          - {name: east, weights: {W: 1, E: -1}, threshold: 1.5}   # g_W - g_E >= 2
          - {name: north, weights: {N: -1, S: 1}, threshold: 0.5}
        identity:
          - {name: NW, all_of: [west, north]}
          - {name: SW, all_of: [west, '!north']}
          - {name: NE, all_of: [east, north]}
          - {name: SE, all_of: [east, '!north']}
          - {name: equator, all_of: ['!west', '!east']}   # |g_E - g_W| <= 1
