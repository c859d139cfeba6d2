/**:
  ros__parameters:
    use_sim_time: true
    control_rate: 100
/ns/fuzz_node:
  ros__parameters:
    llm.timeout: 2.5
