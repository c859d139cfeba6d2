//! sim_node: the simulated GBT-C5A.
//!
//! The DDS-free core: the interface every simulated arm offers ([`arm_backend`]: the fast
//! kinematic arm PPO trains on, and decorators), the rapier physics world with a scene
//! ([`physics`]), the [`watchdog`], the [`executor`] that ties commands to the physics,
//! and the node's parameters and publishing schedule ([`node`]). The robot model and the
//! cell come from `arm_model` and `arm_cell`; main.rs only wires the topics.

pub mod arm_backend;
pub mod executor;
pub mod node;
pub mod physics;
pub mod watchdog;

pub use arm_backend::{
    AccelerationLimited, ArmBackend, GraspOutcome, GripperState, KinematicArmBackend,
};
pub use executor::{ExecutorEvent, SimExecutor};
pub use node::SimNodeParams;
pub use physics::{ArmContact, PhysicsConfig, PhysicsError, PhysicsSnapshot, SimWorld};
pub use watchdog::{Watchdog, WatchdogState};
