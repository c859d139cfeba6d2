//! Executing a validated plan: each sub-goal in order at the control rate, the reach
//! policy for the motion, the precision servo for the last centimetres, gripper steps
//! confirmed from the finger joints, the grasps' poses chosen and the motion previewed
//! before anything moves, and the task status along the way. Time comes in as
//! seconds, so the same code runs in the node, in tests and in benchmarks.

pub mod executor;
pub mod grasp;
pub mod handover;
pub mod joint_move;
pub mod plan;
pub mod precision;
pub mod preview;

pub use executor::{
    ExecutionConfig, ExecutorTick, JointFeedback, StatusEvent, SubgoalExecutor, TaskOutcome,
};
pub use grasp::{Grasp, GraspPlanner, GraspPose};
pub use handover::TakenTasks;
pub use joint_move::{JointMove, JointMoveError};
pub use plan::{ExecutionPlan, PlanChecker, PlanError, PlannedStep, ToolOrientation};
pub use precision::PrecisionServo;
pub use preview::{MotionPreview, PredictedContact, PreviewOutcome};
