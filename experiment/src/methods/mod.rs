//! The methods compared; each drives a [`crate::trial::Trial`] through one scene.

pub mod fusion;
pub mod pure_llm;

pub use fusion::Fusion;
pub use pure_llm::{JointMoveConfig, PureLlm};
