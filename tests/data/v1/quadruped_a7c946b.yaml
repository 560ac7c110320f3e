# yaml-language-server: $schema=genome.schema.json
name: quadruped
description: >
  The organism of the paper's Fig. 4: a body module (uniform division field,
  27 cell types from three segmentation pairs) and two limb modules (tip
  division field, 2 subtypes each; alike in size, two modules so that
  neighbouring legs repel instead of fusing), each triggered in two bottom
  corners of the body: four legs, each grown straight on one heading read
  from the body's own axes and splayed from them. Structural fields (paper
  Fig. 4e-g) make a skeleton: a bone plate under the body joined to a bone
  rod along each leg; the same muscle at every leg's hip, split into a front
  and a back group of one size that contract on a walking schedule; hinged
  hips; hooves with horseshoes.
dimensions: 3
run:
  max_steps: 4000
  max_cells: 3000
  settle_speed: 0.005
numerics:
  method: euler
  dt: 0.1
  skin: 0.2
# What the genome is for (morphogen test genomes/quadruped.yaml; pytest genomes/):
# a body of the paper's size; its 27 regions, of which the four bottom corners become
# legs (23 stay body regions); four legs, each pair of like length; it stands on its
# hooves. Over seeds 0-15 (`morphogen test genomes/quadruped.yaml --seeds 16`): four
# legs in 16, pairs within 40% in 15 and 15 (seed 3's short pair 1.74, seed 0's long
# pair 1.46), stands in 16 (tools/walk_seeds.py); checked here on seeds 0-3.
expect:
  seeds: 4
  checks:
    - {name: several hundred cells, kind: cells, min: 350, max: 600}
    - {name: 23 body regions besides the legs, kind: types, pattern: "body.*", at_least: 23}
    - {name: four legs, kind: pieces, modules: [short_limb, long_limb], count: 4, min_cells: 5,
       min_elongation: 2.0, quorum: 0.9}
    - {name: paired short legs, kind: symmetric_pieces, modules: [short_limb], max_ratio: 1.4,
       quorum: 0.75}
    - {name: paired long legs, kind: symmetric_pieces, modules: [long_limb], max_ratio: 1.4,
       quorum: 0.75}
    - {name: stands on its hooves, kind: stands, seconds: 2, height: 0.8, resting_on: hoof,
       quorum: 0.9}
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
        # a body grown short on one axis may lack a corner region when it triggers: the
        # leg is founded on the cell most like that corner instead of not at all
        trigger_missing: nearest
        # a leg cut away regrows from its socket (morphogen run --ablate long_limb --at end)
        retrigger: true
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
               leading: true, radius: 1, outward: 0.0, shared_heading: true,
               splay: {W-E: 0.5, F-B: 0.5}, splay_frame: axes, heading_frame: axes}
    behaviours:
      gradients:
        g_max: 12
        links: all
        axes:
          - {source: S, seek: {border: 1.0}}      # the base, against the body
          - {source: N, seek: {far_from: [S]}}    # the tip
      adhesion:
        heterotypic: [{with: long_limb, r_e: 1.5, r_0: 1.5}]   # neighbouring legs keep apart
      structure: &limb_structure
        # a rod from base to far end, all but its last cell (the foot stays hoof)
        bone: [{path: [S, S.tip], weights: {S.tip: 1}, min: 1}]
        # the hip: the rod's first two cells at the body and their neighbours within
        # two links (a wide, soft joint that carries the body under strong strokes)
        joint: [{path: [S, S.tip], width: 2, weights: {S: 1}, max: 2}]
        muscle: [{weights: {S: 1}, max: 5}]                   # the trunk (bone stays bone)
        hoof: [{weights: {S.tip: 1}, max: 1}]                 # the foot
        sides: [F, B]
        # matched muscle: every leg gets 24 muscle cells, its own and then the body's
        # flesh nearest its hip, cut into front and back groups of 12 along the body's
        # F-B axis, so every leg swings with the same strength however the legs grew
        muscle_cells: 24
        muscle_from: hip
        # a trot: the diagonal pairs (WSF + ESB, WSB + ESF) swing in antiphase, each
        # leg's front and back muscles alternating, each on for 20% of the cycle (a
        # pause between the strokes): short strong strokes (docs/physics.md)
        gait:
          period: 0.25
          amplitude: 0.8
          groups:
            WSF.F: {phase: 0.0, duty: 0.2}
            WSF.B: {phase: 0.5, duty: 0.2}
            ESB.F: {phase: 0.0, duty: 0.2}
            ESB.B: {phase: 0.5, duty: 0.2}
            WSB.F: {phase: 0.5, duty: 0.2}
            WSB.B: {phase: 0.0, duty: 0.2}
            ESF.F: {phase: 0.5, duty: 0.2}
            ESF.B: {phase: 0.0, duty: 0.2}
      grn: &limb_grn
        segmentation:
          - {name: proximal, weights: {S: -1}, threshold: -4.5}   # g_S <= 4
        identity:
          - {name: base, all_of: [proximal]}
          - {name: tip, all_of: ['!proximal']}
  long_limb:
    sa: {d: 1.4, r_c: 0.6, r_e: 1.0, r_0: 1.15, p: 0.2, delta: 0.5, k: 1.0, gamma: 1.0}
    division: {kind: tip, column: long_limb.S, persistence: 1.0, heading: {N: 1, S: -1},
               leading: true, radius: 1, outward: 0.0, shared_heading: true,
               splay: {W-E: 0.5, F-B: 0.5}, splay_frame: axes, heading_frame: axes}
    behaviours:
      gradients:
        g_max: 12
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
  # each hip is also a hinge on the body's W-E axis: the legs swing fore and aft on
  # their springs but cannot splay, so the body does not sink into the splits
  joints: spring_hinge
  flesh_stiffness: 1200.0
  # horseshoes: each hoof collides as a sphere of two cell radii, rigid with its leg
  horseshoe: 2.0
