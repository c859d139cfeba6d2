//! What the node allows a setpoint to do, per joint: a velocity cap (a fraction of the
//! joint's velocity limit, 10 % by default), an acceleration limit, and a margin kept to
//! the soft (position) limits, braking early enough to stop at the margin.

use arm_model::{JointLimits, ARM_DOF};

#[derive(Clone, Debug, PartialEq)]
pub struct MotionLimits {
    /// Highest |velocity| a setpoint may have (rad/s).
    pub velocity: [f64; ARM_DOF],
    /// Highest |acceleration| of the setpoints while commands arrive (rad/s²).
    pub acceleration: [f64; ARM_DOF],
    /// The setpoints stay inside [lower, upper] (rad): the soft limits minus the margin.
    pub lower: [f64; ARM_DOF],
    pub upper: [f64; ARM_DOF],
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimitsError {
    #[error("velocity_cap_fraction {0} must be in (0, 1]")]
    Cap(f64),
    #[error("acceleration limit of joint {joint} is {value}; it must be finite and positive")]
    Acceleration { joint: usize, value: f64 },
    #[error("soft_limit_margin {margin} rad leaves no room on joint {joint} ([{lower}, {upper}])")]
    Margin {
        joint: usize,
        margin: f64,
        lower: f64,
        upper: f64,
    },
}

impl MotionLimits {
    pub fn new(
        joints: &[JointLimits; ARM_DOF],
        velocity_cap_fraction: f64,
        acceleration: [f64; ARM_DOF],
        soft_limit_margin: f64,
    ) -> Result<Self, LimitsError> {
        if !(velocity_cap_fraction > 0.0 && velocity_cap_fraction <= 1.0) {
            return Err(LimitsError::Cap(velocity_cap_fraction));
        }
        let mut lim = MotionLimits {
            velocity: [0.0; ARM_DOF],
            acceleration,
            lower: [0.0; ARM_DOF],
            upper: [0.0; ARM_DOF],
        };
        for (i, j) in joints.iter().enumerate() {
            let a = acceleration[i];
            if !(a.is_finite() && a > 0.0) {
                return Err(LimitsError::Acceleration { joint: i, value: a });
            }
            lim.velocity[i] = j.velocity * velocity_cap_fraction;
            let (lo, hi) = (j.lower + soft_limit_margin, j.upper - soft_limit_margin);
            if !(soft_limit_margin >= 0.0 && lo < hi) {
                return Err(LimitsError::Margin {
                    joint: i,
                    margin: soft_limit_margin,
                    lower: j.lower,
                    upper: j.upper,
                });
            }
            lim.lower[i] = lo;
            lim.upper[i] = hi;
        }
        Ok(lim)
    }

    /// Whether `q` lies inside the margins (a stream may only start there).
    pub fn contains(&self, q: &[f64; ARM_DOF]) -> Option<usize> {
        (0..ARM_DOF).find(|&i| q[i] < self.lower[i] - 1e-9 || q[i] > self.upper[i] + 1e-9)
    }
}

/// Why a sample's velocity is less than asked.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Limited {
    /// Braking for, or held at, the soft-limit margin.
    pub soft_limit: bool,
    /// Capped to the velocity limit.
    pub velocity: bool,
}

/// One joint, one step of `dt`: from (q, v) towards `v_target` within the limits.
/// `deceleration` overrides the acceleration limit when the target is rest (the ramp).
pub fn step_joint(
    lim: &MotionLimits,
    i: usize,
    q: f64,
    v: f64,
    v_target: f64,
    dt: f64,
    accel: f64,
) -> (f64, f64, Limited) {
    let mut flags = Limited::default();
    let cap = lim.velocity[i];
    let mut target = v_target;
    if target.abs() > cap {
        target = target.clamp(-cap, cap);
        flags.velocity = true;
    }
    // Brake so the joint stops at the margin: |v| ≤ √(2·a·distance left), with the
    // distance counted after this step so the discrete stop lands inside.
    let a_brake = lim.acceleration[i];
    if target > 0.0 {
        let room = (lim.upper[i] - q - v.max(0.0) * dt).max(0.0);
        let vmax = (2.0 * a_brake * room).sqrt();
        if target > vmax {
            target = vmax;
            flags.soft_limit = true;
        }
    } else if target < 0.0 {
        let room = (q - lim.lower[i] + v.min(0.0) * dt).max(0.0);
        let vmax = (2.0 * a_brake * room).sqrt();
        if -target > vmax {
            target = -vmax;
            flags.soft_limit = true;
        }
    }
    let dv = (target - v).clamp(-accel * dt, accel * dt);
    let v_new = v + dv;
    let mut q_new = q + 0.5 * (v + v_new) * dt;
    let mut v_out = v_new;
    if q_new > lim.upper[i] {
        q_new = lim.upper[i];
        v_out = 0.0;
        flags.soft_limit = true;
    } else if q_new < lim.lower[i] {
        q_new = lim.lower[i];
        v_out = 0.0;
        flags.soft_limit = true;
    }
    (q_new, v_out, flags)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> MotionLimits {
        let j = JointLimits {
            lower: -1.0,
            upper: 1.0,
            velocity: 1.0,
            effort: 100.0,
        };
        MotionLimits::new(&[j; ARM_DOF], 0.1, [2.0; ARM_DOF], 0.05).unwrap()
    }

    #[test]
    fn the_cap_is_a_fraction_of_the_limit_and_bad_settings_are_refused() {
        let l = limits();
        assert!((l.velocity[0] - 0.1).abs() < 1e-12);
        assert!((l.upper[3] - 0.95).abs() < 1e-12);
        let j = [JointLimits {
            lower: -0.01,
            upper: 0.01,
            velocity: 1.0,
            effort: 1.0,
        }; ARM_DOF];
        assert!(MotionLimits::new(&j, 0.0, [1.0; 6], 0.0).is_err());
        assert!(MotionLimits::new(&j, 1.5, [1.0; 6], 0.0).is_err());
        assert!(MotionLimits::new(&j, 0.1, [0.0; 6], 0.0).is_err());
        assert!(matches!(
            MotionLimits::new(&j, 0.1, [1.0; 6], 0.02),
            Err(LimitsError::Margin { .. })
        ));
    }

    #[test]
    fn velocity_is_capped_and_acceleration_clamped() {
        let l = limits();
        let (mut q, mut v) = (0.0, 0.0);
        let mut capped = false;
        for _ in 0..200 {
            let (q2, v2, f) = step_joint(&l, 0, q, v, 5.0, 0.001, l.acceleration[0]);
            assert!((v2 - v).abs() <= 2.0 * 0.001 + 1e-12, "acceleration clamp");
            assert!(v2 <= 0.1 + 1e-12);
            capped |= f.velocity;
            q = q2;
            v = v2;
        }
        assert!(capped && (v - 0.1).abs() < 1e-9);
    }

    #[test]
    fn a_joint_driven_at_a_limit_stops_at_the_margin_without_exceeding_it() {
        let l = limits();
        let (mut q, mut v) = (0.9, 0.0);
        let mut braked = false;
        for _ in 0..5000 {
            let (q2, v2, f) = step_joint(&l, 2, q, v, 0.1, 0.001, l.acceleration[2]);
            braked |= f.soft_limit;
            assert!(q2 <= l.upper[2] + 1e-12);
            assert!(
                (v2 - v).abs() <= 2.0 * 0.001 + 1e-9,
                "braking respects the clamp"
            );
            q = q2;
            v = v2;
        }
        assert!(braked);
        assert!(v.abs() < 1e-9, "at rest at the margin, v = {v}");
        assert!(l.upper[2] - q < 1e-3, "stopped {} short", l.upper[2] - q);
        // Moving away from the limit is allowed again.
        let (_, v2, f) = step_joint(&l, 2, q, 0.0, -0.1, 0.001, 2.0);
        assert!(v2 < 0.0 && !f.soft_limit);
    }
}
