//! arm_model: the GBT-C5A as its URDF describes it, and what follows from that alone.
//!
//! - [`robot_model`]: the serial chain base → TCP, each joint's origin, axis and limits,
//!   the gripper's finger joints;
//! - [`joint_limits`]: the limits of one joint and the overlay parameters put on them;
//! - [`kinematics`]: forward kinematics, the geometric Jacobian, damped-least-squares IK;
//! - [`collision`]: the whole arm's collision shapes posed by forward kinematics against
//!   the cell's objects: clearances and swept checks of joint-space motions;
//! - [`motion`]: the joints' motion under velocity, acceleration and position limits,
//!   without physics (the fast arm PPO trains on, and the executors' rate limit).
//!
//! A leaf crate (nalgebra, urdf-rs and parry3d for geometry): everything that moves or checks the arm builds on
//! it, the simulator, the real-arm bridge and the planners alike.

pub mod collision;
pub mod joint_limits;
pub mod kinematics;
pub mod motion;
pub mod robot_model;

pub use joint_limits::{JointLimitOverlay, JointLimits, JointLimitsOverride};
pub use kinematics::{
    tool_yaw, yaw_difference, ArmKinematics, ArmPose, IkError, IkOptions, IkSolution, JointVector,
};
pub use motion::{KinematicArm, MotionError, StepOutcome, DEFAULT_ACCELERATION_LIMIT};
pub use robot_model::{
    JointKind, JointModel, LinkCollision, LinkShape, Mimic, RobotModel, RobotModelError, ARM_DOF,
    BASE_LINK, TCP_LINK,
};

/// The project's URDF in the source tree, for this crate's own tests.
#[cfg(test)]
pub(crate) mod test_support {
    /// A configuration with the tool above the table pointing down (arm_cell's HOME; that
    /// crate sits above this one).
    #[allow(clippy::approx_constant)]
    pub const TOOL_DOWN: crate::JointVector = [-0.3134, 1.8716, -1.9695, 1.6686, -1.5708, -0.2696];

    pub fn project_urdf() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/urdf/gbt_c5a.urdf")
    }
}
