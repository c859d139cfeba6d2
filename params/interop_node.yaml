# Parameters of the scaffolding interop node (tests/interop.rs drives it).
interop_node:
  ros__parameters:
    joint_state_rate: 100.0
    label: probe
