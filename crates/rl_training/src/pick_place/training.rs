//! What a whole-task training run (`kind: pick_place`) needs: the layout pool, kinematic
//! environments, held-out layouts, and what the log is told about grasps and outcomes.

use std::collections::BTreeMap;
use std::sync::Arc;

use arm_model::{ArmKinematics, RobotModel};
use nalgebra::Point3;
use rl_planner::policy::{GripperAction, InputFeatures};

use super::demonstration::demonstrate;
use super::environment::{PickPlaceEnding, PickPlaceEnv};
use super::evaluation::KinematicEvaluation;
use super::layout::{LayoutPool, PickPlaceLayout, Placement};
use super::task::PickPlaceTaskConfig;
use crate::environment::{Environment, Evaluation};
use crate::ppo::{DemonstrationConfig, Demonstrations, PpoConfig, UpdateStats};
use crate::reach::ReachablePool;
use crate::rng::Rng;
use crate::training::{EvaluationConfig, TrainingConfig, TrainingError, TrainingTask};

pub const PICK_PLACE_KIND: &str = "pick_place";

/// A whole-task training run.
pub type PickPlaceTrainingConfig = TrainingConfig<PickPlaceTaskConfig>;

/// The held-out evaluation layouts of a run (own pool, own seed), each starting clear of
/// the obstacles.
pub fn evaluation_layouts(
    run: &PickPlaceTrainingConfig,
    model: &RobotModel,
) -> Vec<PickPlaceLayout> {
    let pool = LayoutPool::sample(
        &ArmKinematics::new(model),
        &run.task,
        512,
        run.evaluation.seed ^ 0xe7a1,
    );
    let n = run.evaluation.episodes;
    let candidates = pool.episodes(&run.task, &model.arm_limits(), 2 * n, run.evaluation.seed);
    let task = Arc::new(run.task.clone());
    let mut env = evaluation_envs(model, &task, &candidates, 1)
        .pop()
        .expect("evaluation_envs gives at least one");
    candidates
        .into_iter()
        .filter(|l| {
            env.reset_to(l);
            env.starts_clear()
        })
        .take(n)
        .collect()
}

/// Environments for evaluating `layouts` (which they reset to; their own draws unused).
pub fn evaluation_envs(
    model: &RobotModel,
    task: &Arc<PickPlaceTaskConfig>,
    layouts: &[PickPlaceLayout],
    n: usize,
) -> Vec<PickPlaceEnv> {
    let pool = Arc::new(LayoutPool {
        placements: layouts
            .iter()
            .map(|l| Placement {
                block: l.block,
                block_yaw: l.block_yaw,
                bin: l.bin,
                others: l.others.clone(),
                pregrasp: [l.start; 2],
                release: l.start,
            })
            .collect(),
        starts: Arc::new(ReachablePool {
            points: vec![Point3::origin(); layouts.len()],
            configurations: layouts.iter().map(|l| l.start).collect(),
        }),
    });
    (0..n.min(layouts.len()).max(1))
        .map(|i| {
            PickPlaceEnv::new(
                model,
                Arc::clone(task),
                Arc::clone(&pool),
                Rng::new(i as u64),
            )
        })
        .collect()
}

impl TrainingTask for PickPlaceTaskConfig {
    type Env = PickPlaceEnv;
    const KIND: &'static str = PICK_PLACE_KIND;

    fn run_defaults() -> TrainingConfig<Self> {
        TrainingConfig {
            kind: PICK_PLACE_KIND.into(),
            name: "pick_place".into(),
            seed: 1,
            total_steps: 1_000_000,
            pool_size: 2048,
            threads: 1,
            evaluation: EvaluationConfig {
                every: 50_000,
                episodes: 64,
                seed: 1_000,
                stop_at_success: None,
            },
            task: PickPlaceTaskConfig::default(),
            demonstrations: None,
            ppo: PpoConfig {
                features: InputFeatures::PickPlace,
                gripper: GripperAction::OpenKeepClose,
                ..Default::default()
            },
        }
    }

    fn problem(&self, run: &TrainingConfig<Self>) -> Option<String> {
        if run.ppo.features != InputFeatures::PickPlace {
            return Some("ppo.features must be pick_place for the whole task".into());
        }
        PickPlaceTaskConfig::problem(self)
    }

    fn training_envs(
        run: &TrainingConfig<Self>,
        model: &RobotModel,
        rng: &mut Rng,
    ) -> Result<Vec<PickPlaceEnv>, TrainingError> {
        let pool = LayoutPool::sample(
            &ArmKinematics::new(model),
            &run.task,
            run.pool_size,
            run.seed ^ 0x9001,
        );
        let want = (run.pool_size / 4).max(1);
        if pool.placements.len() < want || pool.starts.len() < want {
            return Err(TrainingError::Unreachable {
                got: pool.placements.len().min(pool.starts.len()),
                want,
            });
        }
        tracing::info!(
            placements = pool.placements.len(),
            starts = pool.starts.len(),
            "pick-and-place layout pool sampled"
        );
        let pool = Arc::new(pool);
        let task = Arc::new(run.task.clone());
        Ok((0..run.ppo.n_envs)
            .map(|i| {
                PickPlaceEnv::new(
                    model,
                    Arc::clone(&task),
                    Arc::clone(&pool),
                    rng.fork(i as u64),
                )
            })
            .collect())
    }

    fn evaluation_episodes(run: &TrainingConfig<Self>, model: &RobotModel) -> Vec<PickPlaceLayout> {
        evaluation_layouts(run, model)
    }

    fn evaluation_envs(
        run: &TrainingConfig<Self>,
        model: &RobotModel,
        episodes: &[PickPlaceLayout],
        n: usize,
    ) -> Vec<PickPlaceEnv> {
        evaluation_envs(model, &Arc::new(run.task.clone()), episodes, n)
    }

    const DEMONSTRATED: bool = true;

    fn demonstrations(
        run: &TrainingConfig<Self>,
        config: &DemonstrationConfig,
        _model: &RobotModel,
        env: &mut PickPlaceEnv,
    ) -> Option<Demonstrations> {
        Some(demonstrate(env, config, &mut Rng::new(run.seed ^ 0xde30)))
    }

    fn log_update(stats: &UpdateStats, ended: &BTreeMap<PickPlaceEnding, usize>) {
        let total: usize = ended.values().sum();
        let grasped: usize = ended.iter().filter(|((_, g), _)| *g).map(|(_, n)| n).sum();
        let mut outcomes = BTreeMap::<_, usize>::new();
        for ((outcome, _), n) in ended {
            *outcomes.entry(*outcome).or_default() += n;
        }
        tracing::debug!(
            update = stats.update,
            env_steps = stats.env_steps,
            grasp_rate = grasped as f64 / total.max(1) as f64,
            outcomes = ?outcomes,
            "pick-and-place update"
        );
    }

    fn log_evaluation(env_steps: u64, evaluation: &Evaluation<PickPlaceEnding>) {
        let r = KinematicEvaluation::from(evaluation);
        tracing::info!(
            env_steps,
            success = r.success_rate,
            grasp = r.grasp_rate,
            outcomes = ?r.outcomes,
            "pick-and-place evaluation"
        );
    }
}
