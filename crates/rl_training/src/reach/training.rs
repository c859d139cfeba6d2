//! What a reach training run needs: target pools, kinematic environments, held-out
//! episodes.

use std::sync::Arc;

use arm_model::{ArmKinematics, JointLimits, RobotModel, ARM_DOF};
use rl_planner::policy::GripperAction;
use sim_node::KinematicArmBackend;

use super::environment::{draw_episode, kinematic_env, ReachEnv, ReachEpisode};
use super::targets::ReachablePool;
use super::task::ReachTaskConfig;
use crate::ppo::PpoConfig;
use crate::rng::Rng;
use crate::training::{EvaluationConfig, TrainingConfig, TrainingError, TrainingTask};

/// The `kind:` of a reach config (also what a config without one is).
pub const REACH_KIND: &str = "reach";

/// A reach training run.
pub type ReachTrainingConfig = TrainingConfig<ReachTaskConfig>;

/// `n` episodes drawn as training draws them, from their own seed and pool.
pub fn episodes(
    config: &ReachTaskConfig,
    pool: &ReachablePool,
    limits: &[JointLimits; ARM_DOF],
    n: usize,
    seed: u64,
) -> Vec<ReachEpisode> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| draw_episode(config, pool, limits, &mut rng))
        .collect()
}

impl TrainingTask for ReachTaskConfig {
    type Env = ReachEnv<KinematicArmBackend>;
    const KIND: &'static str = REACH_KIND;

    fn run_defaults() -> TrainingConfig<Self> {
        TrainingConfig {
            kind: REACH_KIND.into(),
            name: "reach".into(),
            seed: 1,
            total_steps: 100_000,
            pool_size: 2048,
            threads: 1,
            evaluation: EvaluationConfig::default(),
            task: ReachTaskConfig::default(),
            ppo: PpoConfig::default(),
            demonstrations: None,
        }
    }

    fn problem(&self, run: &TrainingConfig<Self>) -> Option<String> {
        if run.ppo.gripper != GripperAction::Continuous {
            return Some(
                "ppo.gripper must be continuous for reach: a reach policy has no gripper".into(),
            );
        }
        ReachTaskConfig::problem(self)
    }

    fn training_envs(
        run: &TrainingConfig<Self>,
        model: &RobotModel,
        rng: &mut Rng,
    ) -> Result<Vec<Self::Env>, TrainingError> {
        let pool = ReachablePool::sample(
            &ArmKinematics::new(model),
            &run.task.workspace,
            run.pool_size,
            run.seed ^ 0x9001,
        );
        let want = (run.pool_size / 4).max(1);
        if pool.len() < want {
            return Err(TrainingError::Unreachable {
                got: pool.len(),
                want,
            });
        }
        let pool = Arc::new(pool);
        let task = Arc::new(run.task.clone());
        Ok((0..run.ppo.n_envs)
            .map(|i| {
                kinematic_env(
                    model,
                    Arc::clone(&task),
                    Arc::clone(&pool),
                    rng.fork(i as u64),
                )
            })
            .collect())
    }

    fn evaluation_episodes(run: &TrainingConfig<Self>, model: &RobotModel) -> Vec<ReachEpisode> {
        let pool = ReachablePool::sample(
            &ArmKinematics::new(model),
            &run.task.workspace,
            512,
            run.evaluation.seed ^ 0xe7a1,
        );
        episodes(
            &run.task,
            &pool,
            &model.arm_limits(),
            run.evaluation.episodes,
            run.evaluation.seed,
        )
    }

    fn evaluation_envs(
        run: &TrainingConfig<Self>,
        model: &RobotModel,
        episodes: &[ReachEpisode],
        n: usize,
    ) -> Vec<Self::Env> {
        let pool = Arc::new(ReachablePool::of_episodes(episodes));
        let task = Arc::new(run.task.clone());
        (0..episodes.len().min(n))
            .map(|i| {
                kinematic_env(
                    model,
                    Arc::clone(&task),
                    Arc::clone(&pool),
                    Rng::new(i as u64),
                )
            })
            .collect()
    }
}

impl ReachablePool {
    /// The pool of the episodes' targets and starts (environments that are reset to the
    /// episodes draw from it only at construction).
    pub fn of_episodes(episodes: &[ReachEpisode]) -> Self {
        ReachablePool {
            points: episodes.iter().map(|e| e.target).collect(),
            configurations: episodes.iter().map(|e| e.start).collect(),
        }
    }
}
