# rl_planner: executes SubgoalArrays from /subgoals on the arm.
rl_planner:
  ros__parameters:
    control_rate: 60.0
    # Inside this distance of a move_cart target the precision servo finishes the move.
    precision_radius: 0.10
    move_timeout: 10.0
    feedback_timeout: 0.2
    gripper_timeout: 3.0
    # /task_status is repeated this often while a task runs (task_planner watches for it).
    status_period: 0.5
    default_tolerance: 0.01
    max_subgoals: 64
    # The cell's workspace (the same box task_planner checks); min z is the lowest tool z.
    workspace:
      min: [0.15, -0.5, 0.02]
      max: [0.75, 0.5, 0.6]
    # Each plan's motion is previewed against /scene when it arrives; one that would bring
    # an arm link (the tool) nearer than this to an object is refused before the arm moves.
    clearance_margin: 0.01
    tool_clearance_margin: 0.003
    # A grasp may lean the tool up to this far from straight down (rad, 30°; about the
    # fingers' axis) when that keeps the arm clear of what stands next to the block; its yaw
    # always meets the block's faces. 0 keeps every grasp vertical.
    max_grasp_tilt: 0.5236
