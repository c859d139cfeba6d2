# sim_node: the GBT-C5A in rapier physics (the simulator deployment).
# urdf_file and scene_file default to assets/urdf/gbt_c5a.urdf and
# assets/scenes/default.yaml; joint_limits.<joint>.{lower,upper,velocity,effort}
# default to the URDF's values.
sim_node:
  ros__parameters:
    physics_step: 0.004166666666666667   # 1/240 s
    real_time: true
    joint_state_rate: 100.0
    scene_rate: 1.0
    watchdog_timeout: 0.1
    # Each command is scaled so the motion it implies keeps the arm this far from the
    # table, bins and obstacles (the tool: guard_tool_margin).
    collision_guard: true
    guard_margin: 0.005
    guard_tool_margin: 0.003
    frame_id: base_link
