# yaml-language-server: $schema=genome.schema.json
schema_version: 2
name: quadruped_evolved
description: >
  The shipped quadruped (genomes/quadruped.yaml) with longer legs (limb g_max 14), and the
  legs' rake and splay, trot, hooves, compass and muscle that evolution found over the 48
  train and validate bodies per candidate (docs/search.md, "Longer legs, evolved over train
  and validate").
dimensions: 3
expect:
  seeds: 2
  checks:
    - {name: several hundred cells, kind: cells, min: 350, max: 650}
    - {name: four legs, kind: pieces, modules: [short_limb, long_limb], count: 4, min_cells: 5,
       min_elongation: 2.0, quorum: 0.9}
    - {name: stands on its hooves, kind: stands, resting_on: hoof, quorum: 0.9}
    - {name: walks a body length in 10 s, kind: walks, quorum: 0.75}   # on the floor
development:
  modules:
    body:
      sa: {p: 0.05}
      behaviours:
        gradients: {g_max: 6}
        adhesion: {heterotypic: [{with: short_limb, r_0: 1.0}, {with: long_limb, r_0: 1.0}]}
        grn:
          segmentation:   # W-E, N-S and F-B each cut in three: two ends and a middle (M)
            - {name: west, weights: {W: -1, E: 1}, threshold: 2.5}
            - {name: east, weights: {W: 1, E: -1}, threshold: 2.5}
            - {name: north, weights: {N: -1, S: 1}, threshold: 1.5}
            - {name: south, weights: {N: 1, S: -1}, threshold: 1.5}
            - {name: front, weights: {F: -1, B: 1}, threshold: 2.5}
            - {name: back, weights: {F: 1, B: -1}, threshold: 2.5}
          identity:   # 27 identities: one per combination of thirds
            - {name: WNF, all_of: [west, north, front]}
            - {name: WNM, all_of: [west, north, '!front', '!back']}
            - {name: WNB, all_of: [west, north, back]}
            - {name: WMF, all_of: [west, '!north', '!south', front]}
            - {name: WMM, all_of: [west, '!north', '!south', '!front', '!back']}
            - {name: WMB, all_of: [west, '!north', '!south', back]}
            - {name: WSF, all_of: [west, south, front]}
            - {name: WSM, all_of: [west, south, '!front', '!back']}
            - {name: WSB, all_of: [west, south, back]}
            - {name: MNF, all_of: ['!west', '!east', north, front]}
            - {name: MNM, all_of: ['!west', '!east', north, '!front', '!back']}
            - {name: MNB, all_of: ['!west', '!east', north, back]}
            - {name: MMF, all_of: ['!west', '!east', '!north', '!south', front]}
            - {name: MMM, all_of: ['!west', '!east', '!north', '!south', '!front', '!back']}
            - {name: MMB, all_of: ['!west', '!east', '!north', '!south', back]}
            - {name: MSF, all_of: ['!west', '!east', south, front]}
            - {name: MSM, all_of: ['!west', '!east', south, '!front', '!back']}
            - {name: MSB, all_of: ['!west', '!east', south, back]}
            - {name: ENF, all_of: [east, north, front]}
            - {name: ENM, all_of: [east, north, '!front', '!back']}
            - {name: ENB, all_of: [east, north, back]}
            - {name: EMF, all_of: [east, '!north', '!south', front]}
            - {name: EMM, all_of: [east, '!north', '!south', '!front', '!back']}
            - {name: EMB, all_of: [east, '!north', '!south', back]}
            - {name: ESF, all_of: [east, south, front]}
            - {name: ESM, all_of: [east, south, '!front', '!back']}
            - {name: ESB, all_of: [east, south, back]}
          # the bottom (S) corners grow legs, neighbours of two modules (they never fuse)
          triggers: {WSF: short_limb, WSB: long_limb, ESF: long_limb, ESB: short_limb}
          trigger_missing: nearest   # a body lacking a corner founds that leg nearest it
          retrigger: true            # a leg cut away regrows from its socket
    short_limb:   # a leg grows down (away from N), raked back (away from F), splayed out
      division:   # the rake (F) and splay evolved with the gait
        kind: tip
        column: short_limb.S
        polarity: &limb_polarity
          heading: {N: 1, S: -1, F: 0.5845740796830359}
          splay: {W-E: 0.6724367561674169, F-B: 0.32485212713165734}
      behaviours:
        gradients: &limb_gradients
          g_max: 14   # longer legs than the shipped 12
          links: all
          axes:
            - {source: S, seek: {border: 1.0}}      # the base, against the body
            - {source: N, seek: {far_from: [S]}}    # the tip
        adhesion: {heterotypic: [{with: long_limb, r_e: 1.5, r_0: 1.5}]}   # legs keep apart
        grn: &limb_grn
          segmentation: [{name: proximal, weights: {S: -1}, threshold: -4.5}]   # g_S <= 4
          identity: [{name: base, all_of: [proximal]}, {name: tip, all_of: ['!proximal']}]
    long_limb:
      division: {kind: tip, column: long_limb.S, polarity: *limb_polarity}
      behaviours: {gradients: *limb_gradients, grn: *limb_grn}
# a skeleton of one piece (belly plate, column, sockets, leg rods), wide hips, hip muscle
body:
  body:
    bone:
      - {weights: {S: 1}, max: 1}
      - {path: [S, N], weights: {S: 1}, max: 4}
      - {types: [MMM]}
      - {borders: [short_limb, long_limb]}
    connected: true
  short_limb: &limb_body
    bone: [{path: [S, S.tip], weights: {S.tip: 1}, min: 1}]
    joint: [{path: [S, S.tip], width: 2, weights: {S: 1}, max: 2}]
    muscle: [{weights: {S: 1}, max: 5}]
    hoof: [{weights: {S.tip: 1}, max: 1}]
    matched_muscle: {}
  long_limb: *limb_body
# a trot of the diagonal pairs in antiphase on ratchet hooves, each leg with its compass;
# evolved over train and validate (morphogen evolve: the search distribution's mean)
controller:
  gait:
    period: 0.1379529032687188
    amplitude: 0.7595752455826044
    duty: 0.20551002620937825
    groups: {WSF.B: {phase: 0.5}, ESB.B: {phase: 0.5}, WSB.F: {phase: 0.5}, ESF.F: {phase: 0.5}}
  legs: {kind: compass, gain: 9.611261696162199}
  hooves: {kind: ratchet, grip: 1.1496407247849831, glide: 0.0021624114674840744, glide_above: 0.02}
physics:
  muscle_stiffness: 8109.15859167799
