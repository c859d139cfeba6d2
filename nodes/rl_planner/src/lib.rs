//! The paper's lower layer: PPO policies that turn a sub-goal into joint velocities.

pub mod policy;

pub use policy::{ActorCritic, PolicyError, PolicySpec};
