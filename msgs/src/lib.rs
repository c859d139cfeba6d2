//! The message types of the arm_planner graph.
//!
//! Generated at build time from `msg/*.msg` and, for the standard types the graph uses
//! (`STANDARD_INTERFACES` in build.rs), from the standard packages' own .msg files
//! (installed by `scripts/setup.sh`); the one standard message the wheels lack,
//! tf2_msgs/TFMessage, comes from `standard/` (its README says why).
//! Modules follow ROS package names: `arm_planner_msgs::arm_planner_msgs::Subgoal`,
//! `arm_planner_msgs::sensor_msgs::JointState`, ...

#![allow(
    clippy::all,
    clippy::pedantic,
    non_snake_case,
    non_camel_case_types,
    unused,
    unused_qualifications
)]

include!(concat!(env!("OUT_DIR"), "/messages.rs"));

/// Written by hand on top of the generated types, so linted as the rest of the workspace.
#[warn(clippy::all, unused, unused_qualifications)]
pub mod convert;
