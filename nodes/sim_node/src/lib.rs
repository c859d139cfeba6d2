//! sim_node: the simulated GBT-C5A arm.
//!
//! The DDS-free core: the robot model from the URDF ([`robot_model`]), its kinematics
//! ([`kinematics`]), a fast kinematic stand-in for the arm ([`kinematic_backend`]) that
//! PPO training steps millions of times, the scene files ([`scene`]), the rapier physics
//! world ([`physics`]) and the trait both backends implement ([`arm_backend`]); the
//! checks on incoming commands ([`command`]), the [`watchdog`], and the [`executor`] that
//! ties them to the physics for the ROS 2 shell (main.rs).

pub mod arm_backend;
pub mod command;
pub mod executor;
pub mod kinematic_backend;
pub mod kinematics;
pub mod physics;
pub mod robot_model;
pub mod scene;
pub mod watchdog;

pub use arm_backend::{ArmBackend, GraspOutcome, GripperState, KinematicArmBackend};
pub use command::{CommandError, ErrorThrottle, JointVelocityCommand};
pub use executor::{ExecutorEvent, SimExecutor};
pub use kinematic_backend::{BackendError, KinematicArm, StepOutcome};
pub use kinematics::{ArmKinematics, ArmPose, IkError, IkOptions, IkSolution, JointVector};
pub use physics::{ArmContact, PhysicsConfig, PhysicsError, PhysicsSnapshot, SimWorld};
pub use robot_model::{
    default_urdf_path, JointKind, JointLimits, JointLimitsOverride, JointModel, Mimic, RobotModel,
    RobotModelError, ARM_DOF, BASE_LINK, TCP_LINK,
};
pub use scene::{
    default_scene_path, scenes_dir, ObjectKind, Scene, SceneError, SceneObjectSpec,
    DEFAULT_BLOCK_SIZE, HOME,
};
pub use watchdog::{Watchdog, WatchdogState};
