# The paper's pure-RL baseline: one PPO policy for the whole pick-and-place, trained end
# to end on the kinematic GBT-C5A with the emulated grasp (rl_planner::pick_place).
# Observation (44): q, q̇, TCP, block, bin, gripper closed, holding, goal − controlled
# point, tool axis, block in the TCP frame, and the obstacle nearest the upper arm, the
# wrist and the tool (direction and proximity, from the collision model); the network
# also sees Jᵀ·(goal error).
# Actions (7): six normalised joint velocities (Gaussian) and the gripper, a choice of open,
# keep or close (its most likely option acts when deployed).
# Reward: the paper's 10·r_target (+100 on the grasp) + 1·r_dist (−distance to the grasp
# goal) + 10·r_place (+100 on a release over the bin, −0.1·distance to the release point),
# plus potential-based progress shaping, a tilt cost, and penalties for empty closes and
# for episode-ending failures (collisions, knocking the block, dropping it).
# Training imitates a scripted grasp in its first half (`demonstrations:` below); the
# deployed policy is still the one learnt policy for the whole task, with no planner.
kind: pick_place
name: pick_place
seed: 1
total_steps: 4000000
pool_size: 2048
threads: 1
evaluation:
  every: 200000
  episodes: 64
  seed: 1000
task:
  max_steps: 450
  # Blocks, bins and pillars drawn as the experiment draws its scenes (on other seeds):
  # the other blocks and bins and the pillars are obstacles, and touching one ends the
  # episode as a failure.
  clutter: {}
  # Training starts only (evaluation starts near HOME or over the workspace, gripper
  # open): a share of episodes begins over the block (a third of them with the gripper
  # closed on nothing, as a close too early leaves it) or with the block in the gripper.
  pregrasp_start_probability: 0.3
  holding_start_probability: 0.2
ppo:
  n_envs: 32
  n_steps: 128
  epochs: 5
  minibatch_size: 512
  learning_rate: 0.0003
  initial_log_std: -1.0
  features: pick_place
  gripper: open_keep_close
# A scripted grasp (rl_training::pick_place::demonstration: IK towards the task's grasp
# goal, then a close) run from 256 training starts with noise on its joint actions; the
# policy is cloned on its clean actions for 3,000 minibatches before the first rollout, then
# imitates them beside PPO's loss with a weight falling from 1 to 0 by half the budget.
# Without it, when a seed first grasps was luck (0.6 to over 4 M steps).
demonstrations:
  episodes: 256
  pretrain_steps: 3000
  weight: 1.0
  until: 0.5
  noise: 0.2
