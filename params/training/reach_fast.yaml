# The shipped reach recipe (assets/policies/reach.safetensors, seed 1): the paper's "move
# to point" sub-goal, TCP within 0.05 m of a target over the table, 60 Hz joint-velocity
# control from the 18-value state.
# Reward: the paper's 10·r_target (+100 on success) + 1·r_dist (−distance), plus
# potential-based progress shaping 100·(d_before − d_after), which leaves the optimal
# policy unchanged. The network also sees target − TCP and Jᵀ·(target − TCP).
# Sized for throughput: a 128-wide network and 80 gradient steps per 2,048-sample rollout
# (64 environments × 32 steps; 5 epochs of minibatch 128) cost a fraction of what the
# 256-wide network with 160 per 1,024 did, and reach 95 % on every seed tried (1–12, within
# 121 k steps) where the older recipe missed on seeds 3 and 11.
name: reach_fast
seed: 1
total_steps: 150000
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
  n_envs: 64
  n_steps: 32
  epochs: 5
  minibatch_size: 128
  learning_rate: 0.0003
  initial_log_std: -1.0
  features: kinematic
  hidden: 128
