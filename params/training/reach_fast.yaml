# The reach task with 32 environments × 32 steps per rollout: ≥ 95 % (kinematic) within
# 100 k env steps (seed 1: 90,112 steps, 33 s), but 82 % in rapier against the shipped
# reach policy's 92 %, so it is not the shipped one.
# The paper's "move to point" sub-goal: TCP within 0.05 m of a target over the table,
# 60 Hz joint-velocity control from the 18-value state.
# Reward: the paper's 10·r_target (+100 on success) + 1·r_dist (−distance), plus
# potential-based progress shaping 100·(d_before − d_after), which leaves the optimal
# policy unchanged. The network also sees target − TCP and Jᵀ·(target − TCP).
name: reach_fast
seed: 1
total_steps: 100000
pool_size: 2048
evaluation:
  every: 10000
  episodes: 50
  seed: 1000
task:
  success_radius: 0.05
  max_steps: 200
  progress_weight: 100.0
ppo:
  n_envs: 32
  n_steps: 32
  epochs: 10
  minibatch_size: 64
  learning_rate: 0.0003
  initial_log_std: -1.0
  features: kinematic
