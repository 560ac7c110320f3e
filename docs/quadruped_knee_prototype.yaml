# A first knee, grown by recursion (docs/studies.md, "Stairs"): not shipped, it does not stand.
schema_version: 2
name: quadruped_knee_prototype
description: >
  The shipped quadruped (genomes/quadruped.yaml) with legs of two segments: each limb
  grows 8 hops, then its tip region (g_S > 4) becomes a shin module that grows on from
  its own tip; the skeletal links between limb and shin are a joint (a hinge). No
  muscle crosses the knee.
dimensions: 3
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
      division: {kind: tip, column: short_limb.S,
                 polarity: {heading: {N: 1, S: -1, F: 1}, splay: {W-E: 0.5, F-B: 0.5}}}
      behaviours:
        gradients: &limb_gradients
          g_max: 8   # the thigh; the shin grows on from its tip
          links: all
          axes:
            - {source: S, seek: {border: 1.0}}      # the base, against the body
            - {source: N, seek: {far_from: [S]}}    # the tip
        adhesion: {heterotypic: [{with: long_limb, r_e: 1.5, r_0: 1.5}]}   # legs keep apart
        grn:
          segmentation: [{name: proximal, weights: {S: -1}, threshold: -4.5}]   # g_S <= 4
          identity: [{name: base, all_of: [proximal]}, {name: tip, all_of: ['!proximal']}]
          triggers: {tip: short_shin}
    long_limb:
      division: {kind: tip, column: long_limb.S,
                 polarity: {heading: {N: 1, S: -1, F: 1}, splay: {W-E: 0.5, F-B: 0.5}}}
      behaviours:
        gradients: *limb_gradients
        grn:
          segmentation: [{name: proximal, weights: {S: -1}, threshold: -4.5}]
          identity: [{name: base, all_of: [proximal]}, {name: tip, all_of: ['!proximal']}]
          triggers: {tip: long_shin}
    short_shin:   # the distal segment of a leg: grown from the limb's tip, a knee between
      division: {kind: tip, column: short_shin.S, polarity: {heading: {N: 1, S: -1}}}
      behaviours:
        gradients: &shin_gradients
          g_max: 8
          links: all
          axes:
            - {source: S, seek: {border: 1.0}}
            - {source: N, seek: {far_from: [S]}}
        adhesion: {heterotypic: [{with: long_shin, r_e: 1.5, r_0: 1.5}, {with: long_limb, r_e: 1.5, r_0: 1.5}]}
    long_shin:
      division: {kind: tip, column: long_shin.S, polarity: {heading: {N: 1, S: -1}}}
      behaviours:
        gradients: *shin_gradients
        adhesion: {heterotypic: [{with: short_limb, r_e: 1.5, r_0: 1.5}]}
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
    bone: [{path: [S, S.tip]}]
    joint: [{path: [S, S.tip], width: 2, weights: {S: 1}, max: 2}]
    muscle: [{weights: {S: 1}, max: 5}]
    matched_muscle: {}
  long_limb: *limb_body
  short_shin: &shin_body
    bone: [{path: [S, S.tip], weights: {S.tip: 1}, min: 1}]
    hoof: [{weights: {S.tip: 1}, max: 1}]
  long_shin: *shin_body
# a trot of the diagonal pairs in antiphase on ratchet hooves (grip backwards, glide ahead),
# evolved over train and validate (docs/search.md)
controller:
  gait:
    period: 0.12683385024475197
    amplitude: 0.8990808773402598
    groups: {WSF.B: {phase: 0.5}, ESB.B: {phase: 0.5}, WSB.F: {phase: 0.5}, ESF.F: {phase: 0.5}}
  legs: {kind: compass}   # a leg weakens while the body turns toward its side (docs/studies.md)
  hooves: {kind: ratchet, grip: 1.4993357459881622, glide: 0.11597114332966964, glide_above: 0.02}
