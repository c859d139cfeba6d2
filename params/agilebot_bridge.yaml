# agilebot_bridge: the real GBT-C5A behind sim_node's topics (the real-arm deployment).
# urdf_file and scene_file default to assets/urdf/gbt_c5a.urdf and
# assets/scenes/default.yaml (the scene is published as configured: the bridge does not
# perceive, so keep it true to the cell); joint_limits.<joint>.{lower,upper,velocity,effort}
# default to the URDF's values. Every SDK behaviour these rely on: nodes/agilebot_bridge/ASSUMPTIONS.md.
agilebot_bridge:
  ros__parameters:
    sidecar_socket: /tmp/agilebot_bridge.sock
    joint_state_rate: 100.0
    scene_rate: 1.0
    frame_id: base_link
    # Setpoint limits: 10 % of each joint's velocity limit until the cell is proven.
    velocity_cap_fraction: 0.1
    acceleration_limit: 2.0
    soft_limit_margin: 0.05
    # The collision guard on every segment: links kept guard_margin, fingers
    # guard_tool_margin from the scene's table, bins and obstacles (not its blocks).
    collision_guard: true
    guard_margin: 0.005
    guard_tool_margin: 0.003
    # Commands stop: rest within command_timeout + ramp_time. Feedback stops: stop.
    command_timeout: 0.1
    ramp_time: 0.1
    feedback_timeout: 0.2
    lead_segments: 4
    exit_idle_time: 0.5
    enter_timeout: 2.0
    speed_override: 1.0
    unit_check_tolerance: 0.01
    # The operator switches the servo on (pendant, or `servo_on:=true` at run time).
    servo_on_at_start: false
    engaged_controller_states: [CTRL_ENGAGED, CTRL_RUNNING]
    ready_servo_states: [SERVO_IDLE, SERVO_RUNNING]
    allowed_op_modes: [AUTO]
    gripper:
      open_position: 0.04
      closed_position: 0.019
      speed: 0.1
