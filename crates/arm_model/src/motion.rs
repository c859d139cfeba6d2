//! The arm's joint motion without physics: joint velocities in, joint positions out, with
//! the velocity and position limits of the real arm plus an acceleration limit. PPO
//! training runs millions of these steps, so `step` is plain arithmetic on fixed arrays.

use thiserror::Error;

use crate::joint_limits::JointLimits;
use crate::kinematics::JointVector;
use crate::robot_model::{RobotModel, ARM_DOF};

/// Joint acceleration limit (rad/s²) of every joint unless configured otherwise: brisk but
/// well within what a 5 kg-payload cobot's drives manage. Training, the executor's command
/// rate limit and the baselines' trajectories all use it.
pub const DEFAULT_ACCELERATION_LIMIT: f64 = 10.0;

#[derive(Debug, Error, PartialEq)]
pub enum MotionError {
    #[error("acceleration limit of joint {joint} is {value}; it must be finite and positive")]
    InvalidAcceleration { joint: usize, value: f64 },
    #[error("joint {joint}: position {value} is outside [{lower}, {upper}]")]
    PositionOutOfLimits {
        joint: usize,
        value: f64,
        lower: f64,
        upper: f64,
    },
    #[error("joint {joint}: velocity {value} is not finite")]
    InvalidVelocity { joint: usize, value: f64 },
}

/// What limited the last step, one bit per joint (bit `i` = joint `i`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepOutcome {
    /// The command was beyond the velocity limit (or not finite) and was clamped.
    pub velocity_clamped: u8,
    /// The joint reached a position limit and was stopped there.
    pub position_limited: u8,
}

impl StepOutcome {
    pub fn velocity_clamped(&self, joint: usize) -> bool {
        self.velocity_clamped & (1 << joint) != 0
    }

    pub fn position_limited(&self, joint: usize) -> bool {
        self.position_limited & (1 << joint) != 0
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct KinematicArm {
    q: JointVector,
    qdot: JointVector,
    lower: JointVector,
    upper: JointVector,
    max_velocity: JointVector,
    max_acceleration: JointVector,
}

impl KinematicArm {
    /// At rest at q = 0 clamped into the limits, with the default acceleration limit.
    pub fn new(limits: &[JointLimits; ARM_DOF]) -> Self {
        let lower = limits.map(|l| l.lower);
        let upper = limits.map(|l| l.upper);
        Self {
            q: std::array::from_fn(|i| 0.0f64.clamp(lower[i], upper[i])),
            qdot: [0.0; ARM_DOF],
            lower,
            upper,
            max_velocity: limits.map(|l| l.velocity),
            max_acceleration: [DEFAULT_ACCELERATION_LIMIT; ARM_DOF],
        }
    }

    pub fn from_model(model: &RobotModel) -> Self {
        Self::new(&model.arm_limits())
    }

    /// The same acceleration limit for every joint (rad/s²).
    pub fn with_acceleration_limit(mut self, limit: f64) -> Result<Self, MotionError> {
        self.set_acceleration_limits([limit; ARM_DOF])?;
        Ok(self)
    }

    pub fn set_acceleration_limits(&mut self, limits: JointVector) -> Result<(), MotionError> {
        if let Some((joint, &value)) = limits
            .iter()
            .enumerate()
            .find(|(_, a)| !(a.is_finite() && **a > 0.0))
        {
            return Err(MotionError::InvalidAcceleration { joint, value });
        }
        self.max_acceleration = limits;
        Ok(())
    }

    pub fn q(&self) -> &JointVector {
        &self.q
    }

    pub fn qdot(&self) -> &JointVector {
        &self.qdot
    }

    pub fn velocity_limits(&self) -> &JointVector {
        &self.max_velocity
    }

    pub fn acceleration_limits(&self) -> &JointVector {
        &self.max_acceleration
    }

    /// Puts the arm at `q` at rest. Positions outside the limits are an error, not clamped:
    /// a reset to an impossible state is a caller bug worth hearing about.
    pub fn reset(&mut self, q: &JointVector) -> Result<(), MotionError> {
        self.set_state(q, &[0.0; ARM_DOF])
    }

    /// Velocities are taken as given (they may exceed the limits; the next step brings
    /// them back within the acceleration limit).
    pub fn set_state(&mut self, q: &JointVector, qdot: &JointVector) -> Result<(), MotionError> {
        for i in 0..ARM_DOF {
            if !(q[i] >= self.lower[i] && q[i] <= self.upper[i]) {
                return Err(MotionError::PositionOutOfLimits {
                    joint: i,
                    value: q[i],
                    lower: self.lower[i],
                    upper: self.upper[i],
                });
            }
            if !qdot[i].is_finite() {
                return Err(MotionError::InvalidVelocity {
                    joint: i,
                    value: qdot[i],
                });
            }
        }
        self.q = *q;
        self.qdot = *qdot;
        Ok(())
    }

    /// Advances by `dt` seconds towards the commanded joint velocities (rad/s).
    ///
    /// The command is clamped to the velocity limits (non-finite commands count as 0, so a
    /// NaN can never reach the state), the velocity moves towards it by at most
    /// `max_acceleration · dt`, and positions integrate with the trapezoidal rule (exact
    /// for constant acceleration). A joint that would pass a position limit stops at it
    /// with zero velocity: the limits are hard stops, so this is the one place where the
    /// acceleration limit does not hold. A `dt` that is not finite and positive does nothing.
    #[inline]
    #[allow(clippy::needless_range_loop)] // six parallel per-joint arrays, indexed alike
    pub fn step(&mut self, cmd: &JointVector, dt: f64) -> StepOutcome {
        let mut outcome = StepOutcome::default();
        if !(dt.is_finite() && dt > 0.0) {
            return outcome;
        }
        for i in 0..ARM_DOF {
            let vmax = self.max_velocity[i];
            let c = if cmd[i].is_finite() { cmd[i] } else { 0.0 };
            let target = c.clamp(-vmax, vmax);
            if target != cmd[i] {
                outcome.velocity_clamped |= 1 << i;
            }
            let dv_max = self.max_acceleration[i] * dt;
            let v0 = self.qdot[i];
            let v1 = v0 + (target - v0).clamp(-dv_max, dv_max);
            let q1 = self.q[i] + 0.5 * (v0 + v1) * dt;
            if q1 >= self.upper[i] && v1 >= 0.0 {
                self.q[i] = self.upper[i];
                self.qdot[i] = 0.0;
                outcome.position_limited |= 1 << i;
            } else if q1 <= self.lower[i] && v1 <= 0.0 {
                self.q[i] = self.lower[i];
                self.qdot[i] = 0.0;
                outcome.position_limited |= 1 << i;
            } else {
                // Clamping covers the rare case of the trapezoid overshooting while the
                // velocity already points back inside.
                self.q[i] = q1.clamp(self.lower[i], self.upper[i]);
                self.qdot[i] = v1;
            }
        }
        outcome
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::project_urdf;

    fn arm() -> KinematicArm {
        KinematicArm::from_model(&RobotModel::from_urdf_file(project_urdf()).unwrap())
    }

    const DT: f64 = 1.0 / 60.0;

    #[test]
    fn commands_are_clamped_to_the_velocity_limits() {
        let mut a = arm();
        let cmd = [5.0, -5.0, 0.5, -0.25, 2.0, f64::NAN];
        let mut last = StepOutcome::default();
        // 0.5 s: long enough to reach full speed at 10 rad/s², short of any position limit.
        for _ in 0..30 {
            last = a.step(&cmd, DT);
        }
        // URDF velocity limit is 1 rad/s on every joint.
        let want = [1.0, -1.0, 0.5, -0.25, 1.0, 0.0];
        for (i, (v, w)) in a.qdot().iter().zip(want).enumerate() {
            assert!((v - w).abs() < 1e-12, "joint {i}: {v}");
        }
        assert_eq!(last.velocity_clamped, 0b110011);
        assert!(a.q().iter().all(|q| q.is_finite()));
    }

    #[test]
    fn velocity_changes_by_at_most_the_acceleration_limit() {
        let mut a = arm().with_acceleration_limit(4.0).unwrap();
        let mut prev = *a.qdot();
        let mut prev_q = *a.q();
        let mut steps_to_full = None;
        for n in 0..240 {
            // Ramp up, reverse, slow down and stop, 20 steps each.
            let cmd = [1.0, -1.0, 0.3, 0.0][(n / 20) % 4];
            a.step(&[cmd; ARM_DOF], DT);
            for i in 0..ARM_DOF {
                let dv = (a.qdot()[i] - prev[i]).abs();
                assert!(dv <= 4.0 * DT + 1e-12, "step {n} joint {i}: dv = {dv}");
                // Position follows the mean velocity of the step.
                let dq = a.q()[i] - prev_q[i];
                assert!((dq - 0.5 * (a.qdot()[i] + prev[i]) * DT).abs() < 1e-12);
            }
            prev = *a.qdot();
            prev_q = *a.q();
        }
        // From rest, reaching 1 rad/s at 4 rad/s² takes 0.25 s = 15 steps at 60 Hz.
        let mut b = arm().with_acceleration_limit(4.0).unwrap();
        for n in 1..=30 {
            b.step(&[1.0; ARM_DOF], DT);
            if steps_to_full.is_none() && (b.qdot()[0] - 1.0).abs() < 1e-9 {
                steps_to_full = Some(n);
            }
        }
        assert_eq!(steps_to_full, Some(15));
    }

    #[test]
    fn position_limits_stop_the_joint() {
        let mut a = arm();
        let limits = RobotModel::from_urdf_file(project_urdf())
            .unwrap()
            .arm_limits();
        // Joint 3 (index 2) is limited to ±2.81 rad: start near the top and drive up.
        let mut q = [0.0; ARM_DOF];
        q[2] = 2.80;
        q[1] = -1.48;
        a.reset(&q).unwrap();
        let mut cmd = [0.0; ARM_DOF];
        cmd[2] = 1.0;
        cmd[1] = -1.0;
        let mut hit = false;
        for _ in 0..120 {
            let out = a.step(&cmd, DT);
            hit |= out.position_limited(2);
            assert!(a.q()[2] <= limits[2].upper && a.q()[1] >= limits[1].lower);
        }
        assert!(hit);
        assert_eq!(a.q()[2], limits[2].upper);
        assert_eq!(a.qdot()[2], 0.0);
        assert_eq!(a.q()[1], limits[1].lower);
        assert_eq!(a.qdot()[1], 0.0);
        // Commanding away from the limit moves the joint off it again.
        cmd[2] = -1.0;
        a.step(&cmd, DT);
        assert!(a.q()[2] < limits[2].upper && a.qdot()[2] < 0.0);
    }

    #[test]
    fn reset_outside_limits_and_bad_acceleration_are_errors() {
        let mut a = arm();
        let mut q = [0.0; ARM_DOF];
        q[3] = 5.0;
        assert!(matches!(
            a.reset(&q),
            Err(MotionError::PositionOutOfLimits { joint: 3, .. })
        ));
        assert_eq!(a.q(), &[0.0; ARM_DOF]);
        assert!(arm().with_acceleration_limit(0.0).is_err());
        assert!(arm().with_acceleration_limit(f64::INFINITY).is_err());
    }

    #[test]
    fn invalid_dt_changes_nothing() {
        let mut a = arm();
        a.step(&[1.0; ARM_DOF], DT);
        let before = a.clone();
        for dt in [0.0, -DT, f64::NAN, f64::INFINITY] {
            a.step(&[1.0; ARM_DOF], dt);
        }
        assert_eq!(a, before);
    }
}
