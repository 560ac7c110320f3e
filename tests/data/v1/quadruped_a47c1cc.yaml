# yaml-language-server: $schema=genome.schema.json
name: quadruped
description: >
  The organism of the paper's Fig. 4: a body module (uniform division field,
  27 cell types from three segmentation pairs), a short-limb module and a
  long-limb module (tip division field, 2 subtypes each), each limb module
  triggered in two bottom corners of the body: four legs. Structural fields
  (paper Fig. 4e-g) make a skeleton: a bone plate under the body joined to a
  bone rod along each leg; muscle at the base of each leg, split into a front
  and a back group that contract on a walking schedule.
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
      structure:
        # the skeleton's trunk: a plate along the belly (g_S <= 1) with a column up the
        # middle (a shortest S-N path) to a cluster at the centre (region MMM), and a
        # socket where each leg is attached (the body cells touching a limb), all
        # joined into one piece (connected: shortest paths between the pieces ossify)
        bone:
          - {weights: {S: 1}, max: 1}
          - {path: [S, N], weights: {S: 1}, max: 4}
          - {types: [MMM]}
          - {borders: [short_limb, long_limb]}
        connected: true
  short_limb:
    sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.2, delta: 0.5, k: 1.0, gamma: 1.0}
    division: {kind: tip, column: short_limb.S, persistence: 1.0, heading: {N: 1, S: -1},
               leading: true, radius: 1, outward: 1.0}
    behaviours:
      gradients:
        g_max: 10
        links: all
        axes:
          - {source: S, seek: {border: 1.0}}      # the base, against the body
          - {source: N, seek: {far_from: [S]}}    # the tip
      adhesion:
        heterotypic: [{with: long_limb, r_e: 1.5, r_0: 1.5}]   # neighbouring legs keep apart
      structure: &limb_structure
        # a rod from base to far end, all but its last cell (the foot stays hoof)
        bone: [{path: [S, S.tip], weights: {S.tip: 1}, min: 1}]
        # the hip: the rod's end at the body and its neighbours (the muscle around it
        # stays muscle, so it crosses the hip and swings the leg)
        joint: [{path: [S, S.tip], width: 1, weights: {S: 1}, max: 1}]
        muscle: [{weights: {S: 1}, max: 5}]                   # the trunk (bone stays bone)
        hoof: [{weights: {S.tip: 1}, max: 1}]                 # the foot
        sides: [F, B]
        # a trot: the diagonal pairs (WSF + ESB, WSB + ESF) swing in antiphase, each
        # leg's front and back muscles alternating, each on for 40% of the cycle (a
        # pause between the strokes). Chosen on the seed-0 quadruped, where every
        # behave seed and the neighbouring gaits walk too (tools/bench_physics.py);
        # stronger or longer strokes topple it
        gait:
          period: 0.45
          amplitude: 0.35
          groups:
            WSF.F: {phase: 0.0, duty: 0.4}
            WSF.B: {phase: 0.5, duty: 0.4}
            ESB.F: {phase: 0.0, duty: 0.4}
            ESB.B: {phase: 0.5, duty: 0.4}
            WSB.F: {phase: 0.5, duty: 0.4}
            WSB.B: {phase: 0.0, duty: 0.4}
            ESF.F: {phase: 0.5, duty: 0.4}
            ESF.B: {phase: 0.0, duty: 0.4}
      grn: &limb_grn
        segmentation:
          - {name: proximal, weights: {S: -1}, threshold: -4.5}   # g_S <= 4
        identity:
          - {name: base, all_of: [proximal]}
          - {name: tip, all_of: ['!proximal']}
  long_limb:
    sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.2, delta: 0.5, k: 1.0, gamma: 1.0}
    division: {kind: tip, column: long_limb.S, persistence: 1.0, heading: {N: 1, S: -1},
               leading: true, radius: 1, outward: 1.0}
    behaviours:
      gradients:
        g_max: 14
        links: all
        axes:
          - {source: S, seek: {border: 1.0}}
          - {source: N, seek: {far_from: [S]}}
      structure: *limb_structure
      grn: *limb_grn
physics:
  # set the born creature down on the stable face of its hull closest to upright (its
  # legs differ in length, so on its lowest cell it would start by toppling)
  placement: stable
  # light cells, strong muscles and soft hips: the legs swing yet hold the body up;
  # four substeps keep the stiff springs stable (free cells cost nothing: bench_physics)
  substeps: 4
  cell_mass: 0.03
  muscle_stiffness: 20000.0
  joint_stiffness: 8000.0
  flesh_stiffness: 1200.0
