//! Pure LLM (the paper's baseline): the planner's Cartesian waypoints turned into joint
//! targets by IK and executed as joint-space point-to-point moves — what an arm SDK's
//! "move joint" does — with no online optimisation. Each move is a time-optimal,
//! jerk-limited trajectory from Ruckig (rsruckig) under the joint velocity, acceleration
//! and jerk limits, every joint arriving together, tracked with a small position
//! correction; gripper steps wait for the fingers to come to rest. An engineer would give
//! the baseline this rather than a hand-made profile.

use arm_cell::HOME;
use arm_model::{ArmKinematics, IkOptions, JointVector, RobotModel, ARM_DOF};
use rl_planner::execution::{ExecutionConfig, ExecutionPlan, JointMove, PlannedStep};

use crate::trial::Trial;

#[derive(Clone, Debug)]
pub struct JointMoveConfig {
    /// Fraction of each joint's velocity limit at speed_scale 1.
    pub velocity_fraction: f64,
    /// Joint acceleration (rad/s²): the kinematic training model's limit.
    pub acceleration: f64,
    /// Joint jerk (rad/s³): full acceleration is reached in acceleration / jerk seconds.
    /// The default is the executor's own (`ExecutionConfig::jerk_limit`), so the baseline
    /// is not handicapped against fusion.
    pub jerk: f64,
    /// Position correction gain while tracking (1/s).
    pub tracking_gain: f64,
    /// A move ends within this joint error (rad) ...
    pub tolerance: f64,
    /// ... after the profile, or fails this long after it (s).
    pub overtime: f64,
}

impl Default for JointMoveConfig {
    fn default() -> Self {
        let executor = ExecutionConfig::default();
        JointMoveConfig {
            velocity_fraction: 1.0,
            acceleration: executor.acceleration_limit,
            jerk: executor.jerk_limit,
            tracking_gain: 5.0,
            tolerance: 1e-3,
            overtime: 1.5,
        }
    }
}

pub struct PureLlm {
    kinematics: ArmKinematics,
    velocity_limits: JointVector,
    pub moves: JointMoveConfig,
    pub gripper: ExecutionConfig,
}

impl PureLlm {
    pub fn new(model: &RobotModel) -> Self {
        let kinematics = ArmKinematics::new(model);
        let velocity_limits = std::array::from_fn(|i| kinematics.limits()[i].velocity);
        PureLlm {
            kinematics,
            velocity_limits,
            moves: JointMoveConfig::default(),
            gripper: ExecutionConfig::default(),
        }
    }

    pub fn run(&self, trial: &mut Trial, plan: &ExecutionPlan, limit: f64) -> Result<(), String> {
        // IK of each waypoint from the previous joint target, as the SDK would from the
        // current pose.
        let mut seed = trial.feedback().q;
        for (index, step) in plan.steps.iter().enumerate() {
            if trial.time() > limit {
                return Err(format!("not finished after {limit} s"));
            }
            trial.begin_step(index);
            match step {
                PlannedStep::MoveCart {
                    target,
                    speed_scale,
                    tolerance,
                    ..
                } => {
                    let goal = self
                        .kinematics
                        .inverse_tcp_position(target, &seed, &IkOptions::pointing_down())
                        .map_err(|e| format!("step {index}: IK failed: {e}"))?
                        .q;
                    self.joint_move(trial, goal, *speed_scale, Some((target, *tolerance)))
                        .map_err(|e| format!("step {index}: {e}"))?;
                    seed = goal;
                }
                PlannedStep::MoveHome { speed_scale } => {
                    self.joint_move(trial, HOME, *speed_scale, None)
                        .map_err(|e| format!("step {index} (home): {e}"))?;
                    seed = HOME;
                }
                PlannedStep::Gripper { close } => self
                    .gripper_step(trial, *close)
                    .map_err(|e| format!("step {index}: {e}"))?,
            }
        }
        Ok(())
    }

    /// Moves to `goal`; done when the profile has run and the joints are there, or the TCP
    /// is within the step's tolerance of its target (the controller's "in position").
    fn joint_move(
        &self,
        trial: &mut Trial,
        goal: JointVector,
        speed_scale: f64,
        target: Option<(&nalgebra::Point3<f64>, f64)>,
    ) -> Result<(), String> {
        let start = trial.feedback().q;
        let vmax: JointVector = std::array::from_fn(|i| {
            self.velocity_limits[i] * self.moves.velocity_fraction * speed_scale
        });
        let profile = JointMove::new(start, goal, &vmax, self.moves.acceleration, self.moves.jerk)
            .map_err(|e| e.to_string())?;
        let t0 = trial.time();
        loop {
            let t = trial.time() - t0;
            let q = trial.feedback().q;
            let error = (0..ARM_DOF)
                .map(|i| (goal[i] - q[i]).abs())
                .fold(0.0, f64::max);
            let in_position = error <= self.moves.tolerance
                || target
                    .is_some_and(|(p, tol)| (self.kinematics.tcp_position(&q) - p).norm() <= tol);
            if t >= profile.duration && in_position {
                trial.command(&[0.0; ARM_DOF]).map_err(|e| e.to_string())?;
                return Ok(());
            }
            if t > profile.duration + self.moves.overtime {
                return Err(format!(
                    "joint move did not converge ({error:.4} rad off {:.2} s after its profile; {})",
                    self.moves.overtime,
                    trial.contacts()
                ));
            }
            // The command is for the coming period: aim at the reference at its end.
            let (q_ref, v_ref) = profile.sample(t + crate::trial::CONTROL_DT);
            let cmd: JointVector = std::array::from_fn(|i| {
                let v = v_ref[i] + self.moves.tracking_gain * (q_ref[i] - q[i]);
                v.clamp(-self.velocity_limits[i], self.velocity_limits[i])
            });
            trial.command(&cmd).map_err(|e| e.to_string())?;
            trial.advance();
        }
    }

    fn gripper_step(&self, trial: &mut Trial, close: bool) -> Result<(), String> {
        let g = &self.gripper;
        trial.command(&[0.0; ARM_DOF]).map_err(|e| e.to_string())?;
        trial.gripper(close);
        let t0 = trial.time();
        let mut last = trial.feedback().fingers;
        let mut still_since = t0;
        loop {
            trial.command(&[0.0; ARM_DOF]).map_err(|e| e.to_string())?;
            trial.advance();
            let now = trial.time();
            let fingers = trial.feedback().fingers;
            let moved = fingers
                .iter()
                .zip(&last)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if moved > g.finger_still {
                still_since = now;
            }
            last = fingers;
            if now - still_since >= g.gripper_settle && now - t0 >= g.gripper_settle {
                // The executor's rule: every finger nearly shut means nothing is held.
                if close && !last.is_empty() && last.iter().all(|&f| f < g.empty_grasp_gap) {
                    return Err("closed on nothing".into());
                }
                return Ok(());
            }
            if now - t0 > g.gripper_timeout {
                return Err(format!("gripper did not settle in {} s", g.gripper_timeout));
            }
        }
    }
}
