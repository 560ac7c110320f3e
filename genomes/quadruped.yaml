# yaml-language-server: $schema=genome.schema.json
name: quadruped
description: >
  The organism of the paper's Fig. 4: a body module (uniform division field,
  27 cell types from three segmentation pairs), a short-limb module and a
  long-limb module (tip division field, 2 subtypes each), each limb module
  triggered in two bottom corners of the body: four legs.
dimensions: 3
run:
  max_steps: 4000
  max_cells: 3000
  settle_speed: 0.005
numerics:
  method: euler
  dt: 0.1
  skin: 0.2
modules:
  body:
    sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.05, delta: 0.5, k: 1.0, gamma: 1.0}
    division: {kind: random}
    behaviours:
      gradients: {g_max: 6}
      adhesion:
        heterotypic:          # limbs do not stick to the body: a clean interface
          - {with: short_limb, r_0: 1.0}
          - {with: long_limb, r_0: 1.0}
      grn:
        # W-E, N-S and F-B each cut in three: the two ends and the middle.
        segmentation:
          - {name: west, weights: {W: -1, E: 1}, threshold: 2.5}
          - {name: east, weights: {W: 1, E: -1}, threshold: 2.5}
          - {name: north, weights: {N: -1, S: 1}, threshold: 1.5}
          - {name: south, weights: {N: 1, S: -1}, threshold: 1.5}
          - {name: front, weights: {F: -1, B: 1}, threshold: 2.5}
          - {name: back, weights: {F: 1, B: -1}, threshold: 2.5}
        # 27 identities: one per combination of thirds (M: the middle third).
        identity:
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
        # The four bottom (S) corners grow legs; neighbouring legs come from different
        # modules, so that (repelling each other) they never fuse.
        triggers: {WSF: short_limb, WSB: long_limb, ESF: long_limb, ESB: short_limb}
  short_limb:
    sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.2, delta: 0.5, k: 1.0, gamma: 1.0}
    division: {kind: tip, column: short_limb.S, width: 0}
    behaviours:
      gradients:
        g_max: 10
        links: all
        axes:
          - {source: S, seek: {border: 1.0}}      # the base, against the body
          - {source: N, seek: {far_from: [S]}}    # the tip
      adhesion:
        heterotypic: [{with: long_limb, r_0: 1.0}]
      grn: &limb_grn
        segmentation:
          - {name: proximal, weights: {S: -1}, threshold: -4.5}   # g_S <= 4
        identity:
          - {name: base, all_of: [proximal]}
          - {name: tip, all_of: ['!proximal']}
  long_limb:
    sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.2, delta: 0.5, k: 1.0, gamma: 1.0}
    division: {kind: tip, column: long_limb.S, width: 0}
    behaviours:
      gradients:
        g_max: 14
        links: all
        axes:
          - {source: S, seek: {border: 1.0}}
          - {source: N, seek: {far_from: [S]}}
      grn: *limb_grn
