# Default arm_planner scene: three 4 cm blocks and a bin of each colour on the table.
# All poses are in the robot base frame (the base stands on the table top, z = 0);
# position is the centre of the object's bounding box, size its full extents (m).
# Every block and bin is reachable from above with the tool pointing down
# (checked by nodes/sim_node/tests/scene_files.rs).
objects:
  - { id: table, kind: table, color: grey, position: [0.35, 0.0, -0.025], size: [1.2, 1.4, 0.05] }

  - { id: red_block, kind: block, color: red, position: [0.45, -0.15, 0.02] }
  - { id: green_block, kind: block, color: green, position: [0.40, 0.03, 0.02] }
  - { id: blue_block, kind: block, color: blue, position: [0.52, 0.15, 0.02], yaw: 0.3 }

  # Bins are open boxes: a floor and four 1 cm walls inside the given extents.
  - { id: red_bin, kind: bin, color: red, position: [0.28, -0.38, 0.04], size: [0.16, 0.16, 0.08] }
  - { id: blue_bin, kind: bin, color: blue, position: [0.28, 0.38, 0.04], size: [0.16, 0.16, 0.08] }
  - { id: green_bin, kind: bin, color: green, position: [0.62, -0.05, 0.04], size: [0.16, 0.16, 0.08] }
