# yaml-language-server: $schema=genome.schema.json
schema_version: 2
name: disc2d_regions
description: >
  The 2D disc with two pairs of self-placing sources (W, E) and (N, S) and a
  GRN painting four quadrants split by the W-E equatorial band (Fig. 3b-c, 2D).
dimensions: 2
expect:
  seeds: 1
  checks:
    - {name: 300 cells, kind: cells, min: 300, max: 300}
    - {name: five regions, kind: types, pattern: "disc.*", at_least: 5}
development:
  limits: {max_steps: 3000, max_cells: 300, settle_speed: 0.001}
  modules:
    disc:
      sa: {p: 0.05}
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
