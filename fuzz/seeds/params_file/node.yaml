fuzz_node:
  ros__parameters:
    control_rate: 30.0
    max_subgoals: 12
    planner: offline
    real_time: false
    workspace_min: [0.1, -0.4, 0.03]
    llm:
      timeout: 5.0
