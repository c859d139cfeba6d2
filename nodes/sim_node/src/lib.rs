//! sim_node: the simulated GBT-C5A arm.
//!
//! The DDS-free core: the robot model from the URDF ([`robot_model`]), its kinematics
//! ([`kinematics`]) and a fast kinematic stand-in for the arm ([`kinematic_backend`]) that
//! PPO training steps millions of times. The rapier physics backend and the ROS 2 shell
//! build on these.

pub mod kinematic_backend;
pub mod kinematics;
pub mod robot_model;

pub use kinematic_backend::{BackendError, KinematicArm, StepOutcome};
pub use kinematics::{ArmKinematics, ArmPose, IkError, IkOptions, IkSolution, JointVector};
pub use robot_model::{
    default_urdf_path, JointKind, JointLimits, JointLimitsOverride, JointModel, Mimic, RobotModel,
    RobotModelError, ARM_DOF, BASE_LINK, TCP_LINK,
};
