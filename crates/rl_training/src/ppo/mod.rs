//! Proximal Policy Optimisation (Schulman et al. 2017) on tch: the clipped surrogate,
//! GAE(λ) advantages, a value loss, an entropy bonus, Adam with gradient-norm clipping,
//! running observation and return normalisation, a learning-rate schedule, and an optional
//! imitation term on demonstrations.

pub mod batch;
pub mod config;
pub mod demonstrations;
pub mod normaliser;
pub mod rollout;
pub mod trainer;

pub use batch::BatchEnvironment;
pub use config::{LearningRateSchedule, PpoConfig};
pub use demonstrations::{DemonstrationConfig, Demonstrations};
pub use normaliser::RunningMeanStd;
pub use rollout::RolloutBuffer;
pub use trainer::{PpoTrainer, UpdateStats};
