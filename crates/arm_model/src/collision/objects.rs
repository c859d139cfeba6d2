//! What the arm's body is checked against: the cell's objects, each a box in the base frame
//! (the table, a bin's floor or wall, a pillar, a block), and the block the gripper holds,
//! which moves with the tool centre point.

use nalgebra::{Isometry3, Vector3};

/// A static box of the cell. Several boxes may share a name (a bin's floor and walls):
/// reports and allowed contacts go by the name.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionObject {
    pub name: String,
    /// Pose of the box centre in the base frame.
    pub pose: Isometry3<f64>,
    pub half_extents: Vector3<f64>,
}

/// A box held by the gripper: it moves with the TCP and is checked like a link.
#[derive(Clone, Debug, PartialEq)]
pub struct AttachedObject {
    pub name: String,
    /// Pose of the box centre in the TCP frame.
    pub tcp_to_object: Isometry3<f64>,
    pub half_extents: Vector3<f64>,
}
