//! What every arm_planner node needs, one ROS concept per module.
//!
//! A node binary is `RosNode::from_env_args(name, params)`, then publishers and
//! subscriptions with the profiles in [`qos`], then its own loop until
//! [`Shutdown::wait`] resolves. The node's logic lives in its library, not here.

pub mod action;
pub mod context;
pub mod dds_health;
pub mod help;
pub mod logging;
pub mod memory;
pub mod names;
pub mod node;
pub mod parameter_client;
pub mod parameter_services;
pub mod parameters;
pub mod qos;
pub mod ros_args;
pub mod service;
pub mod shutdown;
pub mod wire;

pub use action::{ActionClientOf, ActionServerOf};
pub use context::{
    ContextError, DiscoveryConfig, DiscoveryRange, SecurityConfig, SecurityStrategy, ENCLAVE_FILES,
};
pub use names::NameResolver;
pub use node::{header, NodeConfig, NodeError, RosNode};
pub use parameter_client::{ParameterClient, ParameterClientError};
pub use parameter_services::ParameterChange;
pub use parameters::{
    FromParam, NodeParameters, ParamError, ParamSpec, ParamType, ParamValue, ParameterSet,
};
pub use ros_args::{LogLevel, Remap, RosArgs, RosArgsError};
pub use service::{ServiceClient, ServiceServer};
pub use shutdown::Shutdown;
pub use wire::Wire;

// Re-exported so node crates use the same versions.
pub use ros2_client;
pub use smol;
