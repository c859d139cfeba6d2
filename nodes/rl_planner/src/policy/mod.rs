//! The learned policies as they are shipped and run: the actor-critic [`network`] (saved
//! as safetensors with its card) and its action [`distribution`], the input [`features`]
//! it computes from an observation, and the [`observation`]s themselves.

pub mod distribution;
pub mod features;
pub mod network;
pub mod observation;

pub use distribution::{ActionDistribution, GripperAction};
pub use features::{FeatureMap, InputFeatures, PRECISION_SCALE};
pub use network::{ActorCritic, PolicyError, PolicySpec};
pub use observation::{
    joint_velocities, observation, obstacle_proximity, ACTION_SIZE, OBSERVATION_SIZE,
    OBSTACLE_GROUPS, OBSTACLE_RANGE, PICK_PLACE_ACTION_SIZE, PICK_PLACE_OBSERVATION_SIZE,
};
