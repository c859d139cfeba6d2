//! rl_training: training and measuring the PPO policies that rl_planner runs.
//!
//! One RL [`environment`] trait with two tasks: the paper's sub-goal [`reach`] and the
//! whole [`pick_place`] (the pure-RL baseline). [`environment::VecEnv`] batches either,
//! [`ppo`] trains on the batch, [`training`] runs a whole training from a config file, and
//! [`environment::evaluate`] measures a policy on fixed episodes — on the kinematic arm,
//! or in rapier physics through `sim_node`'s backends. [`curve`] writes the training
//! curves; [`rng`] is the seeded generator everything draws from.

pub mod curve;
pub mod environment;
pub mod pick_place;
pub mod ppo;
pub mod reach;
pub mod rng;
pub mod training;

pub use environment::{evaluate, Environment, Evaluation, StepResult, VecEnv};
pub use ppo::{BatchEnvironment, PpoConfig, PpoTrainer, UpdateStats};
pub use reach::{ReachEnv, ReachTaskConfig, ReachTrainingConfig, ReachablePool};
pub use rng::Rng;
pub use training::{
    config_kind, train, EvaluationConfig, Progress, TrainingConfig, TrainingError, TrainingOutcome,
    TrainingTask,
};
