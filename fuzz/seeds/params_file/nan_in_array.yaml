fuzz_node:
  ros__parameters:
    workspace_min: [.nan, 0.0, 0.1]
