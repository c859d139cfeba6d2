//! A SubgoalArray checked again on arrival: rl_planner may hear from any publisher on
//! /subgoals, so nothing moves until every step is known, finite, inside the workspace
//! and reachable with the tool pointing down.

use arm_cell::HOME;
use arm_model::{ArmKinematics, IkOptions};
use arm_planner_msgs::arm_planner_msgs as apm;
use nalgebra::{Point3, UnitQuaternion, Vector3};

use arm_cell::Workspace;

#[derive(Clone, Debug, PartialEq)]
pub enum PlannedStep {
    MoveCart {
        target: Point3<f64>,
        tolerance: f64,
        speed_scale: f64,
        description: String,
        /// The tool's orientation to turn to on this move; None: straight down, its yaw as
        /// it comes. Not in the message: rl_planner sets it on the moves of a grasp
        /// ([`super::grasp`]).
        tool: Option<ToolOrientation>,
    },
    Gripper {
        close: bool,
    },
    MoveHome {
        speed_scale: f64,
    },
}

/// The tool's orientation on a grasp's moves: turned about the vertical to `yaw`
/// ([`arm_model::tool_yaw`]: the heading of the tool's x axis, the fingers closing across
/// it), then leaning `tilt` from straight down towards that heading (away from it when
/// negative) — about the fingers' own axis, so the pads still meet the block's faces flat.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolOrientation {
    pub yaw: f64,
    pub tilt: f64,
}

impl ToolOrientation {
    /// The tool frame's rotation in the base frame.
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), self.tilt)
    }
}

impl PlannedStep {
    pub fn describe(&self) -> String {
        match self {
            PlannedStep::MoveCart {
                target,
                description,
                tool,
                ..
            } => {
                let mut d = format!(
                    "move_cart to {description} ({:.3}, {:.3}, {:.3})",
                    target.x, target.y, target.z
                );
                if let Some(t) = tool {
                    d += &format!(
                        ", tool at yaw {:.0}° tilted {:.0}°",
                        t.yaw.to_degrees(),
                        t.tilt.to_degrees()
                    );
                }
                d
            }
            PlannedStep::Gripper { close: true } => "close_gripper".into(),
            PlannedStep::Gripper { close: false } => "open_gripper".into(),
            PlannedStep::MoveHome { .. } => "move_home".into(),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct ExecutionPlan {
    pub task_id: String,
    pub steps: Vec<PlannedStep>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("the plan has no sub-goals")]
    Empty,
    #[error("the plan has no task_id")]
    NoTaskId,
    #[error("sub-goal {index}: unknown action_type {action:?} (move_cart, close_gripper, open_gripper, move_home)")]
    UnknownAction { index: usize, action: String },
    #[error("sub-goal {index}: {what} is not finite")]
    NonFinite { index: usize, what: &'static str },
    #[error("sub-goal {index}: {what} = {value} is out of range ({range})")]
    OutOfRange {
        index: usize,
        what: &'static str,
        value: f64,
        range: &'static str,
    },
    #[error("sub-goal {index}: target ({x:.3}, {y:.3}, {z:.3}) is outside the workspace {min:?}..{max:?}")]
    OutsideWorkspace {
        index: usize,
        x: f64,
        y: f64,
        z: f64,
        min: [f64; 3],
        max: [f64; 3],
    },
    #[error("sub-goal {index}: target ({x:.3}, {y:.3}, {z:.3}) is unreachable with the tool pointing down")]
    Unreachable {
        index: usize,
        x: f64,
        y: f64,
        z: f64,
    },
}

/// What every plan is checked against.
#[derive(Clone, Debug)]
pub struct PlanChecker {
    pub workspace: Workspace,
    pub default_tolerance: f64,
    pub max_subgoals: usize,
    pub kinematics: ArmKinematics,
}

impl PlanChecker {
    pub fn check(&self, msg: &apm::SubgoalArray) -> Result<ExecutionPlan, PlanError> {
        if msg.task_id.trim().is_empty() {
            return Err(PlanError::NoTaskId);
        }
        if msg.subgoals.is_empty() {
            return Err(PlanError::Empty);
        }
        if msg.subgoals.len() > self.max_subgoals {
            return Err(PlanError::OutOfRange {
                index: self.max_subgoals,
                what: "number of sub-goals",
                value: msg.subgoals.len() as f64,
                range: "at most max_subgoals",
            });
        }
        let options = IkOptions {
            position_tolerance: 1e-3,
            orientation_tolerance: 1e-2,
            ..IkOptions::pointing_down()
        };
        let mut steps = Vec::with_capacity(msg.subgoals.len());
        for (index, s) in msg.subgoals.iter().enumerate() {
            let speed_scale = match s.speed_scale {
                v if !v.is_finite() => {
                    return Err(PlanError::NonFinite {
                        index,
                        what: "speed_scale",
                    })
                }
                0.0 => 1.0,
                v if v > 0.0 && v <= 1.0 => v,
                value => {
                    return Err(PlanError::OutOfRange {
                        index,
                        what: "speed_scale",
                        value,
                        range: "0 (default) or (0, 1]",
                    })
                }
            };
            let step = match s.action_type.as_str() {
                apm::Subgoal::MOVE_CART => {
                    let p = &s.position;
                    if ![p.x, p.y, p.z].iter().all(|v| v.is_finite()) {
                        return Err(PlanError::NonFinite {
                            index,
                            what: "position",
                        });
                    }
                    let tolerance = match s.tolerance {
                        v if !v.is_finite() => {
                            return Err(PlanError::NonFinite {
                                index,
                                what: "tolerance",
                            })
                        }
                        0.0 => self.default_tolerance,
                        v if v > 0.0 && v <= 0.2 => v,
                        value => {
                            return Err(PlanError::OutOfRange {
                                index,
                                what: "tolerance",
                                value,
                                range: "0 (default) or (0, 0.2] m",
                            })
                        }
                    };
                    let target = Point3::new(p.x, p.y, p.z);
                    if !self.workspace.contains(&[target.x, target.y, target.z]) {
                        return Err(PlanError::OutsideWorkspace {
                            index,
                            x: p.x,
                            y: p.y,
                            z: p.z,
                            min: self.workspace.min,
                            max: self.workspace.max,
                        });
                    }
                    if self
                        .kinematics
                        .inverse_tcp_position(&target, &HOME, &options)
                        .is_err()
                    {
                        return Err(PlanError::Unreachable {
                            index,
                            x: p.x,
                            y: p.y,
                            z: p.z,
                        });
                    }
                    PlannedStep::MoveCart {
                        target,
                        tolerance,
                        speed_scale,
                        description: s.target_description.clone(),
                        tool: None,
                    }
                }
                apm::Subgoal::CLOSE_GRIPPER => PlannedStep::Gripper { close: true },
                apm::Subgoal::OPEN_GRIPPER => PlannedStep::Gripper { close: false },
                apm::Subgoal::MOVE_HOME => PlannedStep::MoveHome { speed_scale },
                other => {
                    return Err(PlanError::UnknownAction {
                        index,
                        action: other.chars().take(40).collect(),
                    })
                }
            };
            steps.push(step);
        }
        Ok(ExecutionPlan {
            task_id: msg.task_id.clone(),
            steps,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arm_model::RobotModel;
    use arm_planner_msgs::geometry_msgs::Point;

    fn checker() -> PlanChecker {
        let model =
            RobotModel::from_urdf_file(arm_cell::AssetRoot::locate().unwrap().urdf()).unwrap();
        PlanChecker {
            workspace: Workspace {
                min: [0.15, -0.5, 0.02],
                max: [0.75, 0.5, 0.6],
            },
            default_tolerance: 0.01,
            max_subgoals: 8,
            kinematics: ArmKinematics::new(&model),
        }
    }

    fn plan(steps: &[(&str, [f64; 3], f64, f64)]) -> apm::SubgoalArray {
        apm::SubgoalArray {
            task_id: "t".into(),
            subgoals: steps
                .iter()
                .map(|(a, p, tol, speed)| apm::Subgoal {
                    action_type: a.to_string(),
                    target_description: "x".into(),
                    position: Point {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                    },
                    tolerance: *tol,
                    speed_scale: *speed,
                })
                .collect(),
            ..Default::default()
        }
    }

    #[test]
    fn good_plan_passes_with_defaults_filled_in() {
        let p = checker()
            .check(&plan(&[
                ("move_cart", [0.45, -0.15, 0.22], 0.0, 0.0),
                ("close_gripper", [0.0; 3], 0.0, 0.0),
                ("move_home", [0.0; 3], 0.0, 0.5),
            ]))
            .unwrap();
        assert_eq!(p.steps.len(), 3);
        assert!(
            matches!(p.steps[0], PlannedStep::MoveCart { tolerance, speed_scale, .. } if tolerance == 0.01 && speed_scale == 1.0)
        );
        assert_eq!(p.steps[2], PlannedStep::MoveHome { speed_scale: 0.5 });
    }

    #[test]
    fn every_bad_subgoal_is_refused_with_its_reason() {
        let c = checker();
        let cases: Vec<(apm::SubgoalArray, &str)> = vec![
            (
                plan(&[("move_cart", [f64::NAN, 0.0, 0.2], 0.0, 0.0)]),
                "not finite",
            ),
            (
                plan(&[("move_cart", [0.4, 0.0, 0.2], f64::INFINITY, 0.0)]),
                "tolerance is not finite",
            ),
            (
                plan(&[("move_cart", [0.4, 0.0, 0.2], -0.1, 0.0)]),
                "tolerance = -0.1",
            ),
            (
                plan(&[("move_cart", [0.4, 0.0, 0.2], 0.0, 1.5)]),
                "speed_scale = 1.5",
            ),
            (
                plan(&[("move_cart", [1.5, 0.0, 0.2], 0.0, 0.0)]),
                "outside the workspace",
            ),
            (
                plan(&[("move_cart", [0.4, 0.0, 0.0], 0.0, 0.0)]),
                "outside the workspace",
            ),
            (
                plan(&[("move_cart", [0.75, 0.5, 0.6], 0.0, 0.0)]),
                "unreachable",
            ),
            (
                plan(&[("teleport", [0.4, 0.0, 0.2], 0.0, 0.0)]),
                "unknown action_type \"teleport\"",
            ),
            (plan(&[]), "no sub-goals"),
            (
                plan(&[("open_gripper", [0.0; 3], 0.0, 0.0); 9]),
                "number of sub-goals",
            ),
        ];
        for (msg, want) in cases {
            let err = c.check(&msg).expect_err(want).to_string();
            assert!(err.contains(want), "{err:?} should contain {want:?}");
        }
        let mut no_id = plan(&[("open_gripper", [0.0; 3], 0.0, 0.0)]);
        no_id.task_id = " ".into();
        assert_eq!(c.check(&no_id), Err(PlanError::NoTaskId));
    }
}
