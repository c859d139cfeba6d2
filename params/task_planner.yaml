# task_planner: instruction -> validated sub-goals (docs/ARCHITECTURE.md).
# planner: auto   = the LLM planner when DEEPSEEK_API_KEY is set, else the offline planner;
#          offline = deterministic English/Chinese planner, no network;
#          llm     = the LLM planner (alias deepseek), also for keyless local servers.
# The key is read from DEEPSEEK_API_KEY only; it never goes into a parameter or a log.
# llm.fallback_offline: when the LLM cannot be reached (connection error, timeout, 429/5xx
# after the retries) plan with the offline planner instead (the SubgoalArray then says
# "offline"). Off by default: the task fails rather than the arm acting on a plan from a
# planner the user did not ask for. An LLM plan that is still invalid after the repair
# rounds always fails the task, fallback or not.
task_planner:
  ros__parameters:
    planner: auto
    executor_wait: 5.0      # s a plan waits for rl_planner on /subgoals before the task fails
    execution_silence_timeout: 2.0  # s without word from rl_planner on a handed-over task before it fails
    handover_resend_period: 0.5     # s between re-sends of a plan rl_planner has not yet reported on (0: once)
    queue_size: 8
    max_instruction_length: 500
    scene_timeout: 5.0
    # Approval gate: every validated plan is shown on /plan_review and nothing moves until
    # `ros2 service call /approve_plan std_srvs/srv/Trigger` (or /reject_plan). Off on the
    # simulator; params/launch/real_arm.yaml turns it on. An action goal can ask for it too.
    require_approval: false
    approval_timeout: 60.0  # s a plan under review waits before the task fails
    llm:
      base_url: https://api.deepseek.com   # Ollama: http://localhost:11434/v1
      model: deepseek-chat
      timeout: 30.0          # s, per request
      max_retries: 3         # after a timeout, connection error, 429 or 5xx
      max_repairs: 2         # rounds with the validation errors fed back
      fallback_offline: false
      json_mode: true
      prompt_dir: ""         # empty: the built-in prompt (assets/prompts)
    safety:
      approach_depth: 0.03
      # The cell's workspace (the same box rl_planner checks); min z is the lowest tool z.
      workspace:
        min: [0.15, -0.5, 0.02]
        max: [0.75, 0.5, 0.6]
      max_reach: 0.8
