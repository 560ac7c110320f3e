# yaml-language-server: $schema=genome.schema.json
schema_version: 2
name: regions
description: >
  The gradients blob with a GRN on top (Fig. 3c): three segmentation genes cut
  the embryo into unequal halves along W-E, N-S and F-B; eight identity genes,
  one per combination, paint the "hidden geography" of the embryo.
dimensions: 3
expect:
  seeds: 1
  checks:
    - {name: eight regions, kind: types, pattern: "body.*", at_least: 8}
development:
  limits: {max_steps: 3000, max_cells: 600, settle_speed: 0.001}
  modules:
    body:
      sa: {p: 0.05}
      behaviours:
        gradients: {links: all}
        grn:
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
