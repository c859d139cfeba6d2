# Only the table: for reach training and for measuring the arm alone on a surface.
objects:
  - { id: table, kind: table, color: grey, position: [0.35, 0.0, -0.025], size: [1.2, 1.4, 0.05] }
