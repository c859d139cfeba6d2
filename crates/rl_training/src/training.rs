//! A whole training run from one config file, for any task: the task's environments
//! batched, PPO, periodic deterministic evaluation on held-out episodes, and the first
//! steps at which the success thresholds were reached. The `train` command and the
//! training benchmark both run this; a task says only what differs ([`TrainingTask`]).

use std::fmt::Debug;
use std::time::Instant;

use arm_model::RobotModel;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::environment::{evaluate, Environment, Evaluation, VecEnv};
use crate::ppo::{DemonstrationConfig, Demonstrations, PpoConfig, PpoTrainer, UpdateStats};
use crate::rng::Rng;
use rl_planner::ActorCritic;

#[derive(Debug, thiserror::Error)]
pub enum TrainingError {
    #[error("training config {path}: {message}")]
    Config { path: String, message: String },
    #[error("the workspace gave only {got} reachable targets (need at least {want}); check task.workspace")]
    Unreachable { got: usize, want: usize },
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvaluationConfig {
    /// Evaluate after the first update past every multiple of this many env steps.
    pub every: u64,
    pub episodes: usize,
    pub seed: u64,
    /// Stop training once an evaluation reaches this success rate.
    pub stop_at_success: Option<f64>,
}

impl Default for EvaluationConfig {
    fn default() -> Self {
        EvaluationConfig {
            every: 10_000,
            episodes: 50,
            seed: 1_000,
            stop_at_success: None,
        }
    }
}

/// What a task (the `task:` section of a config) adds to a training run.
pub trait TrainingTask: Clone + Debug + PartialEq + DeserializeOwned {
    type Env: Environment;
    /// The config's `kind:`.
    const KIND: &'static str;
    /// A whole run's defaults for this task.
    fn run_defaults() -> TrainingConfig<Self>;
    /// The first thing wrong with the task section, if any.
    fn problem(&self, run: &TrainingConfig<Self>) -> Option<String>;
    /// The training environments, one per `rng` fork, on their pool (drawn from the seed).
    fn training_envs(
        run: &TrainingConfig<Self>,
        model: &RobotModel,
        rng: &mut Rng,
    ) -> Result<Vec<Self::Env>, TrainingError>;
    /// The held-out evaluation episodes (own pool, own seed).
    fn evaluation_episodes(
        run: &TrainingConfig<Self>,
        model: &RobotModel,
    ) -> Vec<<Self::Env as Environment>::Episode>;
    /// At most `n` environments to evaluate `episodes` on (they are reset to them).
    fn evaluation_envs(
        run: &TrainingConfig<Self>,
        model: &RobotModel,
        episodes: &[<Self::Env as Environment>::Episode],
        n: usize,
    ) -> Vec<Self::Env>;
    /// Demonstrations of the task collected on `env` (one of the training environments,
    /// reset afterwards), for a run with a `demonstrations:` section; None when the task
    /// has no demonstrator (the run's config is then refused).
    fn demonstrations(
        _run: &TrainingConfig<Self>,
        _config: &DemonstrationConfig,
        _model: &RobotModel,
        _env: &mut Self::Env,
    ) -> Option<Demonstrations> {
        None
    }
    /// Whether [`TrainingTask::demonstrations`] gives any.
    const DEMONSTRATED: bool = false;
    /// Tells the log what the latest update's episodes did (optional).
    fn log_update(
        _stats: &UpdateStats,
        _ended: &std::collections::BTreeMap<<Self::Env as Environment>::Ending, usize>,
    ) {
    }
    /// Tells the log what an evaluation found (optional).
    fn log_evaluation(
        _env_steps: u64,
        _evaluation: &Evaluation<<Self::Env as Environment>::Ending>,
    ) {
    }
}

/// A training run: the task, PPO, the budget and the evaluation schedule.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields, bound(deserialize = "T: TrainingTask"))]
pub struct TrainingConfig<T> {
    /// The task: `reach` (the default) or `pick_place`.
    pub kind: String,
    /// Names the policy ("reach", "pick_place").
    pub name: String,
    pub seed: u64,
    pub total_steps: u64,
    /// Targets, or layouts and start poses, drawn for training (evaluation draws its own).
    pub pool_size: usize,
    /// libtorch intra-op threads; 1 is fastest for these small nets.
    pub threads: i32,
    pub evaluation: EvaluationConfig,
    pub task: T,
    pub ppo: PpoConfig,
    /// Demonstrations to imitate early in training (tasks with a demonstrator only).
    pub demonstrations: Option<DemonstrationConfig>,
}

impl<T: TrainingTask> Default for TrainingConfig<T> {
    fn default() -> Self {
        T::run_defaults()
    }
}

/// The `kind:` of a training config's text: `reach` when it has none.
pub fn config_kind(yaml: &str) -> String {
    serde_yaml::from_str::<serde_yaml::Value>(yaml)
        .ok()
        .and_then(|v| v.get("kind").and_then(|k| k.as_str()).map(str::to_string))
        .unwrap_or_else(|| crate::reach::REACH_KIND.into())
}

impl<T: TrainingTask> TrainingConfig<T> {
    pub fn from_yaml_str(yaml: &str, path: &str) -> Result<Self, TrainingError> {
        let config: Self = serde_yaml::from_str(yaml).map_err(|e| TrainingError::Config {
            path: path.into(),
            message: e.to_string(),
        })?;
        if let Some(message) = config.problem() {
            return Err(TrainingError::Config {
                path: path.into(),
                message,
            });
        }
        Ok(config)
    }

    pub fn from_yaml_file(path: &std::path::Path) -> Result<Self, TrainingError> {
        let text = std::fs::read_to_string(path).map_err(|e| TrainingError::Config {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_yaml_str(&text, &path.display().to_string())
    }

    pub fn problem(&self) -> Option<String> {
        if self.kind != T::KIND {
            return Some(format!("kind `{}` is not `{}`", self.kind, T::KIND));
        }
        if self.total_steps == 0 || self.pool_size == 0 || self.threads < 1 {
            return Some("total_steps, pool_size and threads must be at least 1".into());
        }
        if self.evaluation.every == 0 || self.evaluation.episodes == 0 {
            return Some("evaluation.every and evaluation.episodes must be at least 1".into());
        }
        if let Some(d) = &self.demonstrations {
            if !T::DEMONSTRATED {
                return Some(format!(
                    "demonstrations: the {} task has no demonstrator",
                    T::KIND
                ));
            }
            if let Some(p) = d.problem() {
                return Some(p);
            }
        }
        self.task.problem(self).or_else(|| self.ppo.problem())
    }
}

/// One evaluation during training.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvaluationPoint {
    pub env_steps: u64,
    /// Wall time since training started, evaluations included (s).
    pub wall_s: f64,
    pub success_rate: f64,
    pub mean_final_distance: f64,
}

/// The first evaluation at or above a success threshold.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ThresholdReached {
    pub success: f64,
    pub env_steps: u64,
    pub wall_s: f64,
}

pub struct TrainingOutcome {
    pub policy: ActorCritic,
    pub updates: Vec<UpdateStats>,
    pub evaluations: Vec<EvaluationPoint>,
    pub reached: Vec<ThresholdReached>,
    pub env_steps: u64,
    pub wall_s: f64,
    /// Seconds spent in evaluation, included in `wall_s`.
    pub evaluation_s: f64,
}

/// What the progress callback sees after every update.
pub struct Progress<'a> {
    pub stats: &'a UpdateStats,
    pub evaluation: Option<&'a EvaluationPoint>,
    pub total_steps: u64,
    pub wall_s: f64,
}

/// Success thresholds reported by every run.
pub const THRESHOLDS: [f64; 2] = [0.90, 0.95];

/// Adds the thresholds that evaluation `p` crosses for the first time.
pub fn record_thresholds(reached: &mut Vec<ThresholdReached>, p: &EvaluationPoint) {
    for th in THRESHOLDS {
        if p.success_rate >= th && !reached.iter().any(|x| x.success == th) {
            reached.push(ThresholdReached {
                success: th,
                env_steps: p.env_steps,
                wall_s: p.wall_s,
            });
        }
    }
}

/// The environments a run evaluates on at once.
const EVALUATION_BATCH: usize = 64;

/// Trains `config`'s task on `model`; `on_update` sees every update, `on_checkpoint` the
/// policy at every evaluation.
pub fn train<T: TrainingTask>(
    config: &TrainingConfig<T>,
    model: &RobotModel,
    mut on_update: impl FnMut(&Progress),
    mut on_checkpoint: impl FnMut(&ActorCritic, u64),
) -> Result<TrainingOutcome, TrainingError> {
    let in_memory = |message: String| TrainingError::Config {
        path: "(in memory)".into(),
        message,
    };
    if let Some(message) = config.problem() {
        return Err(in_memory(message));
    }
    tch::set_num_threads(config.threads);
    let start = Instant::now();
    let mut rng = Rng::new(config.seed);
    let mut envs = T::training_envs(config, model, &mut rng)?;
    let demonstrations = config.demonstrations.as_ref().map(|d| {
        let shown = T::demonstrations(config, d, model, &mut envs[0]).unwrap_or_default();
        tracing::info!(
            episodes = shown.episodes,
            tried = shown.tried,
            steps = shown.steps(<T::Env as Environment>::ACTION_SIZE),
            "demonstrations collected"
        );
        (shown, d.clone())
    });
    let mut vec_env = VecEnv::new(envs);
    let eval_episodes = T::evaluation_episodes(config, model);
    let mut eval_envs = T::evaluation_envs(config, model, &eval_episodes, EVALUATION_BATCH);
    let mut trainer =
        PpoTrainer::new(config.ppo.clone(), config.seed, model, &vec_env).map_err(in_memory)?;
    if let Some((shown, d)) = demonstrations {
        trainer.imitate(&shown, d);
    }
    let mut updates = Vec::new();
    let mut evaluations = Vec::new();
    let mut reached: Vec<ThresholdReached> = Vec::new();
    let mut next_eval = config.evaluation.every;
    let mut evaluation_s = 0.0;
    while trainer.env_steps < config.total_steps {
        let progress = trainer.env_steps as f64 / config.total_steps as f64;
        let stats = trainer.iterate(&mut vec_env, progress);
        T::log_update(&stats, &vec_env.take_tally());
        let mut point = None;
        let last = trainer.env_steps >= config.total_steps;
        if trainer.env_steps >= next_eval || last {
            while next_eval <= trainer.env_steps {
                next_eval += config.evaluation.every;
            }
            let t = Instant::now();
            let r = evaluate(&trainer.policy, &mut eval_envs, &eval_episodes);
            evaluation_s += t.elapsed().as_secs_f64();
            T::log_evaluation(trainer.env_steps, &r);
            let p = EvaluationPoint {
                env_steps: trainer.env_steps,
                wall_s: start.elapsed().as_secs_f64(),
                success_rate: r.success_rate,
                mean_final_distance: r.mean_final_distance,
            };
            record_thresholds(&mut reached, &p);
            evaluations.push(p.clone());
            point = Some(p);
            on_checkpoint(&trainer.policy, trainer.env_steps);
        }
        on_update(&Progress {
            stats: &stats,
            evaluation: point.as_ref(),
            total_steps: config.total_steps,
            wall_s: start.elapsed().as_secs_f64(),
        });
        updates.push(stats);
        let stop = config
            .evaluation
            .stop_at_success
            .is_some_and(|s| point.as_ref().is_some_and(|p| p.success_rate >= s));
        if stop {
            break;
        }
    }
    Ok(TrainingOutcome {
        env_steps: trainer.env_steps,
        wall_s: start.elapsed().as_secs_f64(),
        evaluation_s,
        policy: trainer.policy,
        updates,
        evaluations,
        reached,
    })
}
