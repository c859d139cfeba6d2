//! The arm's whole body against the cell, as MoveIt's planning scene has it: every link's
//! collision shape from the URDF (the fingers included) posed by forward kinematics, the
//! block the gripper holds, and the cell's objects.
//!
//! - [`body`]: the arm's collision parts, where they are at a configuration, and how far
//!   any of their points can move per radian of each joint (what makes the swept check
//!   sound);
//! - [`objects`]: what the arm must keep clear of, and what it may hold;
//! - [`checker`]: the queries — the clearance of one configuration (the distance, the
//!   closest link and object) and a swept check of a joint-space segment by conservative
//!   advancement, whose steps are bounded by the clearance so that no step can pass
//!   through a thin wall.
//!
//! parry3d (rapier's own geometry library, f32) computes every distance.

pub mod body;
pub mod checker;
pub mod objects;

pub use body::{ArmBody, BodyError};
pub use checker::{
    Clearance, ClearanceMargins, CollisionChecker, MotionClearance, MotionContact, NearestPoints,
    UnknownName,
};
pub use objects::{AttachedObject, CollisionObject};
