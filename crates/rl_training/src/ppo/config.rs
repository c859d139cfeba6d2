//! The PPO hyper-parameters (a training config's `ppo:` section) and their learning-rate
//! schedule.

use serde::Deserialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LearningRateSchedule {
    Constant,
    /// Linear from the initial rate to `final_learning_rate` over the training budget.
    Linear,
}

/// The PPO hyper-parameters; the training config's `ppo:` section.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Environments stepped as one batch.
    pub n_envs: usize,
    /// Steps per environment in one rollout (batch = n_envs · n_steps).
    pub n_steps: usize,
    pub epochs: usize,
    pub minibatch_size: usize,
    pub gamma: f64,
    pub gae_lambda: f64,
    pub clip_range: f64,
    pub value_coef: f64,
    pub entropy_coef: f64,
    pub max_grad_norm: f64,
    pub learning_rate: f64,
    pub final_learning_rate: f64,
    pub schedule: LearningRateSchedule,
    /// Scale rewards by the running standard deviation of the discounted return.
    pub normalise_rewards: bool,
    pub hidden: i64,
    /// What the network sees besides the state.
    pub features: rl_planner::policy::InputFeatures,
    /// How the last action drives a gripper: `continuous` (a Gaussian dimension, as the
    /// other actions) or `open_keep_close` (a three-way choice; whole-task policies).
    pub gripper: rl_planner::policy::GripperAction,
    pub initial_log_std: f64,
    /// Stop an update's epochs early when the approximate KL passes this.
    pub target_kl: Option<f64>,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            n_envs: 16,
            n_steps: 64,
            epochs: 10,
            minibatch_size: 256,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_range: 0.2,
            value_coef: 0.5,
            entropy_coef: 0.0,
            max_grad_norm: 0.5,
            learning_rate: 3e-4,
            final_learning_rate: 0.0,
            schedule: LearningRateSchedule::Linear,
            normalise_rewards: true,
            hidden: 256,
            features: rl_planner::policy::InputFeatures::default(),
            gripper: rl_planner::policy::GripperAction::Continuous,
            initial_log_std: -0.5,
            target_kl: None,
        }
    }
}

impl PpoConfig {
    pub fn batch_size(&self) -> usize {
        self.n_envs * self.n_steps
    }

    pub fn problem(&self) -> Option<String> {
        if self.n_envs == 0 || self.n_steps == 0 || self.epochs == 0 || self.minibatch_size == 0 {
            return Some(
                "ppo.n_envs, n_steps, epochs and minibatch_size must be at least 1".into(),
            );
        }
        if self.minibatch_size > self.batch_size() {
            return Some(format!(
                "ppo.minibatch_size {} is larger than the batch n_envs·n_steps = {}",
                self.minibatch_size,
                self.batch_size()
            ));
        }
        let unit = [("gamma", self.gamma), ("gae_lambda", self.gae_lambda)];
        if let Some((n, v)) = unit.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
            return Some(format!("ppo.{n} = {v} must be in [0, 1]"));
        }
        let positive = [
            ("clip_range", self.clip_range),
            ("max_grad_norm", self.max_grad_norm),
            ("learning_rate", self.learning_rate),
        ];
        if let Some((n, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Some(format!("ppo.{n} = {v} must be finite and positive"));
        }
        let non_negative = [
            ("value_coef", self.value_coef),
            ("entropy_coef", self.entropy_coef),
            ("final_learning_rate", self.final_learning_rate),
        ];
        if let Some((n, v)) = non_negative
            .iter()
            .find(|(_, v)| !(v.is_finite() && *v >= 0.0))
        {
            return Some(format!("ppo.{n} = {v} must be finite and non-negative"));
        }
        if self.hidden < 1 {
            return Some("ppo.hidden must be at least 1".into());
        }
        None
    }

    /// The learning rate when `progress` (0..1) of the budget is spent.
    pub fn learning_rate_at(&self, progress: f64) -> f64 {
        match self.schedule {
            LearningRateSchedule::Constant => self.learning_rate,
            LearningRateSchedule::Linear => {
                let p = progress.clamp(0.0, 1.0);
                self.learning_rate + (self.final_learning_rate - self.learning_rate) * p
            }
        }
    }
}
