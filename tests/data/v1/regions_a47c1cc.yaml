# yaml-language-server: $schema=genome.schema.json
name: regions
description: >
  The gradients blob with a GRN on top (Fig. 3c): three segmentation genes cut
  the embryo into unequal halves along W-E, N-S and F-B; eight identity genes,
  one per combination, paint the "hidden geography" of the embryo.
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
      gradients: {links: all}
      grn:
        steepness: 8
        segmentation:
          - {name: west, weights: {W: -1, E: 1}, threshold: 1.5}   # the western ~40%
          - {name: north, weights: {N: -1, S: 1}, threshold: 0.5}  # the northern half
          - {name: front, weights: {F: -1, B: 1}, threshold: -1.5} # the front ~60%
        identity:
          - {name: WNF, all_of: [west, north, front]}
          - {name: WNB, all_of: [west, north, '!front']}
          - {name: WSF, all_of: [west, '!north', front]}
          - {name: WSB, all_of: [west, '!north', '!front']}
          - {name: ENF, all_of: ['!west', north, front]}
          - {name: ENB, all_of: ['!west', north, '!front']}
          - {name: ESF, all_of: ['!west', '!north', front]}
          - {name: ESB, all_of: ['!west', '!north', '!front']}
