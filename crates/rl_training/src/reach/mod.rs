//! The paper's sub-goal task, "move to a point": the tool centre point to a target with
//! normalised joint velocities, rewarded r = 10·r_target + 1·r_dist. [`task`] poses it,
//! [`targets`] says where targets and start poses come from, [`environment`] is the RL
//! environment on any arm backend, [`training`] what a run of it needs.

pub mod environment;
pub mod targets;
pub mod task;
pub mod training;

pub use environment::{draw_episode, kinematic_env, ReachEnding, ReachEnv, ReachEpisode};
pub use targets::{ReachablePool, TRAINING_REGION};
pub use task::ReachTaskConfig;
pub use training::{episodes, ReachTrainingConfig, REACH_KIND};
