//! The vocabulary of a task as the graph carries it: a sub-goal and its kinds
//! (`arm_planner_msgs/Subgoal`), and the states of a task
//! (`arm_planner_msgs/TaskStatus.state`). arm_planner_msgs converts them from and to the
//! messages, on their constants.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// What one sub-goal asks of the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionType {
    /// Move the tool centre point to the sub-goal's position.
    MoveCart,
    CloseGripper,
    OpenGripper,
    /// Return to the home configuration; the position is ignored.
    MoveHome,
}

impl ActionType {
    pub const ALL: [ActionType; 4] = [
        Self::MoveCart,
        Self::CloseGripper,
        Self::OpenGripper,
        Self::MoveHome,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Self::MoveCart => "move_cart",
            Self::CloseGripper => "close_gripper",
            Self::OpenGripper => "open_gripper",
            Self::MoveHome => "move_home",
        }
    }
}

impl fmt::Display for ActionType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown action_type {0:?} (move_cart, close_gripper, open_gripper, move_home)")]
pub struct UnknownAction(pub String);

impl FromStr for ActionType {
    type Err = UnknownAction;
    fn from_str(s: &str) -> Result<Self, UnknownAction> {
        Self::ALL
            .into_iter()
            .find(|a| a.as_str() == s)
            .ok_or_else(|| UnknownAction(s.to_owned()))
    }
}

/// Success radius of a sub-goal when the plan does not say (m).
pub const DEFAULT_TOLERANCE: f64 = 0.01;
/// Fraction of the joint velocity limits when the plan does not say: all of it. Near
/// objects the executor slows down by itself (the precision servo's deceleration, the
/// collision guard), so a plan needs no slow steps to be safe.
pub const DEFAULT_SPEED_SCALE: f64 = 1.0;

/// One step, field for field `arm_planner_msgs/Subgoal`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Subgoal {
    pub action_type: ActionType,
    pub target_description: String,
    /// Tool-centre-point target (m, base frame). For gripper steps it is where the tool is
    /// when the gripper acts (informative); for move_home it is zero.
    pub position: [f64; 3],
    /// Success radius (m).
    pub tolerance: f64,
    /// Fraction of the joint velocity limits, (0, 1].
    pub speed_scale: f64,
}

impl Subgoal {
    pub fn new(
        action_type: ActionType,
        description: impl Into<String>,
        position: [f64; 3],
    ) -> Self {
        Self {
            action_type,
            target_description: description.into(),
            position,
            tolerance: DEFAULT_TOLERANCE,
            speed_scale: DEFAULT_SPEED_SCALE,
        }
    }

    pub fn move_cart(description: impl Into<String>, position: [f64; 3]) -> Self {
        Self::new(ActionType::MoveCart, description, position)
    }

    pub fn close_gripper(description: impl Into<String>, at: [f64; 3]) -> Self {
        Self::new(ActionType::CloseGripper, description, at)
    }

    pub fn open_gripper(description: impl Into<String>, at: [f64; 3]) -> Self {
        Self::new(ActionType::OpenGripper, description, at)
    }

    pub fn move_home() -> Self {
        Self::new(ActionType::MoveHome, "home", [0.0; 3])
    }

    pub fn with_speed(mut self, speed_scale: f64) -> Self {
        self.speed_scale = speed_scale;
        self
    }

    pub fn with_tolerance(mut self, tolerance: f64) -> Self {
        self.tolerance = tolerance;
        self
    }
}

/// Where a task is in its life: planned, executed, then ended one of three ways.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum TaskState {
    Planning,
    Executing,
    Succeeded,
    Failed,
    Cancelled,
}

impl TaskState {
    pub const ALL: [TaskState; 5] = [
        Self::Planning,
        Self::Executing,
        Self::Succeeded,
        Self::Failed,
        Self::Cancelled,
    ];

    /// The constant's name in `TaskStatus.msg`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Planning => "PLANNING",
            Self::Executing => "EXECUTING",
            Self::Succeeded => "SUCCEEDED",
            Self::Failed => "FAILED",
            Self::Cancelled => "CANCELLED",
        }
    }

    /// Succeeded, failed or cancelled: nothing more happens to the task.
    pub fn is_terminal(self) -> bool {
        matches!(self, Self::Succeeded | Self::Failed | Self::Cancelled)
    }
}

impl fmt::Display for TaskState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_types_parse_from_their_names_only() {
        for a in ActionType::ALL {
            assert_eq!(a.as_str().parse::<ActionType>(), Ok(a));
        }
        assert_eq!(
            "MoveCart".parse::<ActionType>(),
            Err(UnknownAction("MoveCart".into()))
        );
    }

    #[test]
    fn only_the_three_ends_are_terminal() {
        let terminal: Vec<_> = TaskState::ALL
            .into_iter()
            .filter(|s| s.is_terminal())
            .collect();
        assert_eq!(
            terminal,
            [
                TaskState::Succeeded,
                TaskState::Failed,
                TaskState::Cancelled
            ]
        );
    }
}
