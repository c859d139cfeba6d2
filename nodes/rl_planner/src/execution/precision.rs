//! The precision mode: a resolved-rate Cartesian servo (damped least squares on the full
//! 6-D Jacobian) that takes the TCP the last few centimetres to a target with the tool
//! pointing straight down and comes to rest there. The reach policy is trained to 5 cm;
//! a grasp of a 4 cm block needs better than 1 cm and a vertical tool.

use arm_model::{ArmKinematics, JointVector, ARM_DOF};
use nalgebra::{Matrix6, Point3, Vector3, Vector6};
use serde::Deserialize;

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PrecisionServo {
    /// Linear gain (1/s): commanded TCP speed per metre of error.
    pub gain: f64,
    /// Fastest commanded TCP speed (m/s).
    pub max_speed: f64,
    /// Angular gain (1/s) turning the tool axis to straight down; 0 leaves it free.
    pub orientation_gain: f64,
    /// Damping λ of J·Jᵀ + λ²I near singularities.
    pub damping: f64,
}

impl Default for PrecisionServo {
    fn default() -> Self {
        PrecisionServo {
            gain: 4.0,
            max_speed: 0.15,
            orientation_gain: 3.0,
            damping: 0.03,
        }
    }
}

impl PrecisionServo {
    /// Joint velocities (rad/s, before any limit scaling) towards `target`.
    pub fn command(
        &self,
        kinematics: &ArmKinematics,
        q: &JointVector,
        target: &Point3<f64>,
    ) -> JointVector {
        let pose = kinematics.tcp_pose(q);
        let tcp = Point3::from(pose.translation.vector);
        let mut v = (target - tcp) * self.gain;
        if v.norm() > self.max_speed {
            v *= self.max_speed / v.norm();
        }
        let tool_z = pose.rotation * Vector3::z();
        // Perpendicular to the tool axis, so the rotation about it (yaw) stays as it is.
        let w = tool_z.cross(&-Vector3::z()) * self.orientation_gain;
        let twist = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z);
        let j = kinematics.tcp_jacobian(q);
        let jjt = j * j.transpose() + Matrix6::identity() * (self.damping * self.damping);
        let dq = match jjt.try_inverse() {
            Some(inv) => j.transpose() * inv * twist,
            None => Vector6::zeros(),
        };
        std::array::from_fn(|i| if dq[i].is_finite() { dq[i] } else { 0.0 })
    }
}

/// Scales `v` as a whole so that no joint exceeds `fraction` of its velocity limit
/// (keeps the direction, unlike per-joint clamping).
pub fn scale_to_limits(v: &JointVector, limits: &JointVector, fraction: f64) -> JointVector {
    let worst = (0..ARM_DOF)
        .map(|i| v[i].abs() / (limits[i] * fraction))
        .fold(0.0, f64::max);
    if worst > 1.0 {
        v.map(|x| x / worst)
    } else {
        *v
    }
}
