//! agilebot_bridge: the real GBT-C5A behind sim_node's topics.
//!
//! The node subscribes /joint_velocity_cmd and /gripper_cmd and publishes /joint_states,
//! /scene (from parameters), /robot_description and /task_status (refusals, alarms,
//! stops), exactly as sim_node does, so a deployment swaps the two. The arm itself is
//! reached through a sidecar process on Agilebot's Python SDK (`sidecar/`), over the
//! versioned local-socket protocol in [`protocol`].
//!
//! One module per concept: [`protocol`] (frames, version, messages), [`streaming`]
//! (velocity → 1 ms position samples in 10-sample segments), [`limits`] (velocity cap,
//! acceleration clamp, soft-limit margin), [`watchdog`], [`readiness`] (the start gate),
//! [`gripper`] (the finger model), [`units`] (degrees/millimetres at the SDK boundary),
//! [`link`] (the socket), [`bridge`] (the state machine that ties them together) and
//! [`params`] (the node's parameters).
//! What the SDK manual does not say and the code assumes is listed in ASSUMPTIONS.md.

pub mod bridge;
pub mod gripper;
pub mod limits;
pub mod link;
pub mod params;
pub mod protocol;
pub mod readiness;
pub mod streaming;
pub mod units;
pub mod watchdog;

pub use bridge::{Bridge, BridgeConfig, JointStateOut, Report, Severity};
pub use gripper::GripperModel;
pub use limits::{LimitsError, MotionLimits};
pub use link::{LinkError, LinkEvent, SidecarLink};
pub use params::AgilebotBridgeParams;
pub use readiness::ReadinessRules;
pub use streaming::{SetpointStreamer, Target};
