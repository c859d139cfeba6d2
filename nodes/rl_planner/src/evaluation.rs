//! Deterministic evaluation of a policy on fixed episodes: the success rate the targets
//! are stated in, with steps, final distance and TCP path length.

use nalgebra::Point3;
use sim_node::{ArmBackend, JointVector};

use crate::environment::{draw_episode, ReachEnv, OBSERVATION_SIZE};
use crate::policy::ActorCritic;
use crate::rng::Rng;
use crate::task::TaskConfig;
use crate::workspace::ReachablePool;

/// One evaluation episode: where the arm starts and where it must go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Episode {
    pub start: JointVector,
    pub target: Point3<f64>,
}

/// `n` episodes drawn as training draws them, from their own seed and pool.
pub fn episodes(
    config: &TaskConfig,
    pool: &ReachablePool,
    limits: &[sim_node::JointLimits; 6],
    n: usize,
    seed: u64,
) -> Vec<Episode> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let (start, target) = draw_episode(config, pool, limits, &mut rng);
            Episode { start, target }
        })
        .collect()
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct EvaluationResult {
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: f64,
    /// Mean control steps of the successful episodes.
    pub mean_steps_to_success: f64,
    pub mean_final_distance: f64,
    /// Mean TCP path length of the successful episodes (m).
    pub mean_path_length: f64,
}

/// Runs every episode with the policy's mean action, `envs.len()` at a time.
pub fn evaluate<B: ArmBackend>(
    policy: &ActorCritic,
    envs: &mut [ReachEnv<B>],
    episodes: &[Episode],
) -> EvaluationResult {
    let mut result = EvaluationResult {
        episodes: episodes.len(),
        ..Default::default()
    };
    let (mut steps_sum, mut dist_sum, mut path_sum) = (0.0, 0.0, 0.0);
    for chunk in episodes.chunks(envs.len().max(1)) {
        let active_envs = &mut envs[..chunk.len()];
        for (env, ep) in active_envs.iter_mut().zip(chunk) {
            env.reset_to(&ep.start, ep.target);
        }
        let mut running: Vec<bool> = vec![true; chunk.len()];
        let mut steps = vec![0usize; chunk.len()];
        let mut path = vec![0.0f64; chunk.len()];
        let mut obs = vec![0f32; chunk.len() * OBSERVATION_SIZE];
        while running.iter().any(|&r| r) {
            for (i, env) in active_envs.iter().enumerate() {
                obs[i * OBSERVATION_SIZE..(i + 1) * OBSERVATION_SIZE]
                    .copy_from_slice(&env.observe());
            }
            let actions = policy.act_batch(&obs);
            for (i, env) in active_envs.iter_mut().enumerate() {
                if !running[i] {
                    continue;
                }
                let before = env.backend.tcp_position();
                let r = env.step(&actions[i * 6..(i + 1) * 6]);
                path[i] += (env.backend.tcp_position() - before).norm();
                steps[i] += 1;
                if r.terminated || r.truncated {
                    running[i] = false;
                    dist_sum += r.distance;
                    if r.success {
                        result.successes += 1;
                        steps_sum += steps[i] as f64;
                        path_sum += path[i];
                    }
                }
            }
        }
    }
    let n = result.episodes.max(1) as f64;
    let s = result.successes.max(1) as f64;
    result.success_rate = result.successes as f64 / n;
    result.mean_final_distance = dist_sum / n;
    result.mean_steps_to_success = steps_sum / s;
    result.mean_path_length = path_sum / s;
    result
}
