# Two blocks with a tall obstacle between them: a pick-and-place that must go over or
# around the pillar. Base frame, table top at z = 0; centres and full extents in m.
objects:
  - { id: table, kind: table, color: grey, position: [0.35, 0.0, -0.025], size: [1.2, 1.4, 0.05] }

  - { id: red_block, kind: block, color: red, position: [0.45, -0.20, 0.02] }
  - { id: blue_block, kind: block, color: blue, position: [0.45, 0.20, 0.02] }

  - { id: pillar, kind: obstacle, color: grey, position: [0.45, 0.0, 0.10], size: [0.06, 0.06, 0.20] }

  - { id: red_bin, kind: bin, color: red, position: [0.28, 0.40, 0.04], size: [0.16, 0.16, 0.08] }
  - { id: blue_bin, kind: bin, color: blue, position: [0.28, -0.40, 0.04], size: [0.16, 0.16, 0.08] }
