//! Lower bounds for one scenario, which no method can beat: how short the tool's path and
//! how quick the task could possibly be. Every method's numbers are reported as ratios to
//! these, so a scene that is simply far or near does not flatter or punish a method.
//!
//! The task, for every method: from the start pose, get the tool to the block's centre,
//! close the gripper on it, and carry it until its bottom clears the bin's rim above the
//! bin's centre (where opening drops it in).

use arm_cell::HOME;
use arm_model::{ArmKinematics, IkOptions, JointVector, RobotModel, ARM_DOF};
use nalgebra::Point3;
use serde::Serialize;

use crate::scenario::Scenario;

#[derive(Clone, Debug, Serialize)]
pub struct LowerBounds {
    /// Straight lines start → grasp → release (m).
    pub straight_line: f64,
    /// Each joint at its velocity limit from the start to the grasp and on to the
    /// release configuration, the slowest joint setting each leg's time, plus the fingers
    /// closing at their own limit (s). Optimistic: no acceleration time (the simulator
    /// imposes none) and the tool-down IK branch nearest the start.
    pub time_optimal: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum BoundsError {
    #[error("no tool-down IK solution for the {0}")]
    Unreachable(&'static str),
}

pub fn lower_bounds(
    model: &RobotModel,
    kinematics: &ArmKinematics,
    scenario: &Scenario,
    finger_open: f64,
) -> Result<LowerBounds, BoundsError> {
    let block = scenario.object(&scenario.block);
    let bin = scenario.object(&scenario.bin);
    let start = kinematics.tcp_position(&HOME);
    let grasp = Point3::from(block.position);
    let release = Point3::new(
        bin.position[0],
        bin.position[1],
        bin.top_z() + 0.5 * block.size[2],
    );
    let straight_line = (grasp - start).norm() + (release - grasp).norm();

    let ik = |target: &Point3<f64>, seed: &JointVector, what| {
        kinematics
            .inverse_tcp_position(target, seed, &IkOptions::pointing_down())
            .map(|s| s.q)
            .map_err(|_| BoundsError::Unreachable(what))
    };
    let q_grasp = ik(&grasp, &HOME, "grasp")?;
    let q_release = ik(&release, &q_grasp, "release")?;
    let leg = |a: &JointVector, b: &JointVector| {
        (0..ARM_DOF)
            .map(|i| (b[i] - a[i]).abs() / kinematics.limits()[i].velocity)
            .fold(0.0, f64::max)
    };
    // Fingers travel from open to the block's faces (the pads are ≈ 1 mm proud).
    let finger_speed = model
        .gripper_joints()
        .iter()
        .map(|j| j.limits.velocity)
        .fold(f64::INFINITY, f64::min);
    let travel = (finger_open - (0.5 * block.size[1] - 0.001)).max(0.0);
    let close = if finger_speed.is_finite() && finger_speed > 0.0 {
        travel / finger_speed
    } else {
        0.0
    };
    Ok(LowerBounds {
        straight_line,
        time_optimal: leg(&HOME, &q_grasp) + close + leg(&q_grasp, &q_release),
    })
}
