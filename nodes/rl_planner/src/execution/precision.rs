//! The precision mode: a resolved-rate Cartesian servo (damped least squares on the full
//! 6-D Jacobian) that takes the TCP the last few centimetres to a target with the tool
//! pointing straight down and comes to rest there. The reach policy is trained to 5 cm;
//! a grasp of a 4 cm block needs better than 1 cm and a vertical tool, or the grasp's
//! orientation when the plan sets one.

use arm_model::{tool_yaw, yaw_difference, ArmKinematics, JointVector, ARM_DOF};
use nalgebra::{Matrix6, Point3, UnitQuaternion, Vector3, Vector6};
use serde::Deserialize;

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PrecisionServo {
    /// Linear gain (1/s): commanded TCP speed per metre of error.
    pub gain: f64,
    /// Fastest commanded TCP speed (m/s).
    pub max_speed: f64,
    /// The commanded TCP speed never exceeds what stops the TCP at the target at this
    /// deceleration (m/s²): fast on a long vertical move, gentle where it ends.
    pub deceleration: f64,
    /// Angular gain (1/s) turning the tool axis to straight down; 0 leaves it free.
    pub orientation_gain: f64,
    /// The tool's turning rate never exceeds what stops it straight down at this angular
    /// deceleration (rad/s²).
    pub angular_deceleration: f64,
    /// With an orientation to turn to, the TCP keeps this far (m) from its target per radian
    /// the tool's axis still has to swing: a turn the descent left behind (its share of the
    /// joints' speed is what the translation leaves free) finishes before the fingers reach
    /// the table. Without it, a short descent arrived with the tool still tilted, and turning
    /// it there swept a fingertip at the table: the collision guard held the arm (seed 77,
    /// 3 of 200 grasps stalled for 10 s).
    pub standoff_per_radian: f64,
    /// Damping λ of J·Jᵀ + λ²I near singularities.
    pub damping: f64,
}

impl Default for PrecisionServo {
    fn default() -> Self {
        PrecisionServo {
            gain: 20.0,
            max_speed: 0.8,
            deceleration: 2.0,
            // At 20 the wrist joint fell into a ±1 rad/s limit cycle about the target through
            // the real-arm bridge and its controller's latency (tests/agilebot_bridge.rs, 2 of
            // 3 runs once the transits came in at full speed); at 10, 11 of 11 settled.
            orientation_gain: 10.0,
            angular_deceleration: 10.0,
            standoff_per_radian: 0.1,
            damping: 0.03,
        }
    }
}

/// A servo command in three parts: the translation (with the tool-down correction when no
/// orientation is planned), the turn to a planned orientation that swings the tool's axis,
/// and the turn about the tool's own axis, which the roll joint makes alone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoCommand {
    pub translation: JointVector,
    pub rotation: JointVector,
    pub roll: JointVector,
}

impl ServoCommand {
    /// The joint velocities within `fraction` of `limits`: the translation scaled to fit,
    /// the turn with the speed it leaves free — a planned turn never slows the approach
    /// (at 1 rad/s per joint it would: a 45° turn at the servo's angular rate asks the
    /// wrist for three times its limit), and it completes as the translation settles. The
    /// roll joint's part is added with its own joint's room only: the translation does not
    /// use that joint, so a yaw turns while the wrist is saturated by a descent (held back
    /// with the rest, the grasp's yaw waited for the descent's end: +0.3 s on some grasps).
    pub fn within_limits(&self, limits: &JointVector, fraction: f64) -> JointVector {
        let moved = add_within_limits(
            &scale_to_limits(&self.translation, limits, fraction),
            &self.rotation,
            limits,
            fraction,
        );
        add_within_limits(&moved, &self.roll, limits, fraction)
    }
}

impl PrecisionServo {
    /// The command (rad/s, before any limit scaling) towards `target`, the tool turning to
    /// `orientation` if given (else straight down, its yaw as it is).
    pub fn command(
        &self,
        kinematics: &ArmKinematics,
        q: &JointVector,
        target: &Point3<f64>,
        orientation: Option<&UnitQuaternion<f64>>,
        roll_joint: Option<usize>,
    ) -> ServoCommand {
        let pose = kinematics.tcp_pose(q);
        let tcp = Point3::from(pose.translation.vector);
        let error = target - tcp;
        let distance = error.norm();
        let swing = orientation.map_or(0.0, |want| {
            (pose.rotation * Vector3::z()).angle(&(want * Vector3::z()))
        });
        let to_go = (distance - self.standoff_per_radian * swing).max(0.0);
        let speed = (self.gain * to_go)
            .min(self.max_speed)
            .min((2.0 * self.deceleration * to_go).sqrt());
        let v = if distance > 0.0 {
            error * (speed / distance)
        } else {
            Vector3::zeros()
        };
        match orientation {
            None => ServoCommand {
                translation: self.joint_rates(kinematics, q, v, self.tool_down_rate(&pose)),
                rotation: [0.0; ARM_DOF],
                roll: [0.0; ARM_DOF],
            },
            Some(want) => {
                let w = self.turn_rate(&pose, want);
                let mut roll = [0.0; ARM_DOF];
                // The part about the tool's axis goes to the roll joint when its axis is
                // the tool's.
                let axis = pose.rotation * Vector3::z();
                let w = match roll_joint
                    .and_then(|r| Some((r, roll_axis_rate(kinematics, q, r, &axis)?)))
                {
                    Some((r, rate)) => {
                        let about = w.dot(&axis);
                        roll[r] = about / rate;
                        w - axis * about
                    }
                    None => w,
                };
                ServoCommand {
                    translation: self.joint_rates(kinematics, q, v, Vector3::zeros()),
                    rotation: self.joint_rates(kinematics, q, Vector3::zeros(), w),
                    roll,
                }
            }
        }
    }

    /// Joint velocities that turn the tool towards straight down and leave the TCP where
    /// it is: added to the reach policy's command in free space, so that a move ends with
    /// the tool ready for the vertical move that follows (the policy leaves it free).
    pub fn turn_tool_down(&self, kinematics: &ArmKinematics, q: &JointVector) -> JointVector {
        let pose = kinematics.tcp_pose(q);
        self.joint_rates(kinematics, q, Vector3::zeros(), self.tool_down_rate(&pose))
    }

    /// The roll joint's velocity turning the tool's yaw to `yaw` (the other joints still):
    /// in free space the reach policy leaves the roll joint idle, so a grasp's yaw is
    /// reached on the way there, the servo left with little to turn.
    pub fn turn_roll_to_yaw(
        &self,
        kinematics: &ArmKinematics,
        q: &JointVector,
        roll_joint: usize,
        yaw: f64,
    ) -> JointVector {
        let error = yaw_difference(yaw, tool_yaw(&kinematics.tcp_pose(q)));
        let rate = (self.orientation_gain * error.abs())
            .min((2.0 * self.angular_deceleration * error.abs()).sqrt())
            .copysign(error);
        let mut v = [0.0; ARM_DOF];
        v[roll_joint] = rate / roll_yaw_rate(kinematics, q, roll_joint);
        v
    }

    /// The tool's angular velocity towards `want` along the shortest rotation, at the rate
    /// that stops it there at the angular deceleration.
    fn turn_rate(
        &self,
        pose: &nalgebra::Isometry3<f64>,
        want: &UnitQuaternion<f64>,
    ) -> Vector3<f64> {
        // The rotation still to go, in the base frame (world-frame angular velocity).
        let error = (want * pose.rotation.inverse()).scaled_axis();
        let angle = error.norm();
        if angle < 1e-12 {
            return Vector3::zeros();
        }
        let rate =
            (self.orientation_gain * angle).min((2.0 * self.angular_deceleration * angle).sqrt());
        error * (rate / angle)
    }

    /// Angular velocity turning the tool axis to straight down, perpendicular to the axis
    /// so the rotation about it (yaw) stays as it is.
    fn tool_down_rate(&self, pose: &nalgebra::Isometry3<f64>) -> Vector3<f64> {
        let tool_z = pose.rotation * Vector3::z();
        let axis = tool_z.cross(&-Vector3::z());
        let tilt = tool_z.angle(&-Vector3::z());
        let rate =
            (self.orientation_gain * tilt).min((2.0 * self.angular_deceleration * tilt).sqrt());
        if axis.norm() > 1e-12 {
            axis * (rate / axis.norm())
        } else {
            Vector3::zeros()
        }
    }

    /// Damped least squares: joint rates for the TCP twist (v, w).
    fn joint_rates(
        &self,
        kinematics: &ArmKinematics,
        q: &JointVector,
        v: Vector3<f64>,
        w: Vector3<f64>,
    ) -> JointVector {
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

/// How fast the tool turns about its own axis per unit of the roll joint at `q` (±1), or
/// None when the joint's axis is not the tool's (`tool_axis`, in the base frame).
fn roll_axis_rate(
    kinematics: &ArmKinematics,
    q: &JointVector,
    roll_joint: usize,
    tool_axis: &Vector3<f64>,
) -> Option<f64> {
    // The Jacobian's angular column is the joint's axis in the base frame.
    let joint_axis: Vector3<f64> = kinematics
        .tcp_jacobian(q)
        .fixed_view::<3, 1>(3, roll_joint)
        .into_owned();
    let rate = joint_axis.dot(tool_axis);
    (rate.abs() > 0.99 && (joint_axis.norm() - rate.abs()).abs() < 1e-6).then_some(rate)
}

/// How fast the tool's yaw turns per unit of the roll joint at `q` (±1 with the tool down:
/// the joint's axis is the tool's; 1 when the tool is too far from down to tell).
pub fn roll_yaw_rate(kinematics: &ArmKinematics, q: &JointVector, roll_joint: usize) -> f64 {
    let mut turned = *q;
    turned[roll_joint] += 0.1;
    let rate = yaw_difference(
        tool_yaw(&kinematics.tcp_pose(&turned)),
        tool_yaw(&kinematics.tcp_pose(q)),
    ) / 0.1;
    if rate.abs() > 0.5 {
        rate
    } else {
        1.0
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

/// `base + α·extra` with the largest α in [0, 1] that keeps every joint within `fraction`
/// of its limit, when `base` is within it: the extra motion uses only the speed `base`
/// leaves free.
pub fn add_within_limits(
    base: &JointVector,
    extra: &JointVector,
    limits: &JointVector,
    fraction: f64,
) -> JointVector {
    let alpha = (0..ARM_DOF)
        .map(|i| {
            let limit = limits[i] * fraction;
            // The room left before +limit (extra positive) or -limit (extra negative).
            if extra[i] > 0.0 {
                (limit - base[i]) / extra[i]
            } else if extra[i] < 0.0 {
                (limit + base[i]) / -extra[i]
            } else {
                f64::INFINITY
            }
        })
        .fold(1.0, f64::min)
        .max(0.0);
    std::array::from_fn(|i| base[i] + alpha * extra[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use arm_cell::{AssetRoot, HOME};
    use arm_model::RobotModel;

    /// Regression (seed 77, scenes 57, 99, 191 of the experiment once the descents became
    /// 5 cm): the grasp's turn, lagging behind a short descent, was finished at the bottom,
    /// where it swept a fingertip at the table and the collision guard held the arm.
    #[test]
    fn a_tool_still_to_swing_holds_the_tcp_short_of_its_target_until_it_has_turned() {
        let model = RobotModel::from_urdf_file(AssetRoot::locate().unwrap().urdf()).unwrap();
        let k = ArmKinematics::new(&model);
        let servo = PrecisionServo::default();
        let pose = k.tcp_pose(&HOME);
        let target = Point3::from(pose.translation.vector) - Vector3::z() * 0.01;
        let norm = |v: &JointVector| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        // 1 cm above the target with 0.3 rad still to lean (a 3 cm standoff): turn only.
        let lean = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.3) * pose.rotation;
        let c = servo.command(&k, &HOME, &target, Some(&lean), None);
        assert!(norm(&c.translation) < 1e-12, "{c:?}");
        assert!(norm(&c.rotation) > 0.1, "{c:?}");
        // Turned: it goes down.
        let c = servo.command(&k, &HOME, &target, Some(&pose.rotation), None);
        assert!(norm(&c.translation) > 0.1, "{c:?}");
        // A turn about the tool's own axis (the roll joint's) does not hold it back.
        let yawed = pose.rotation * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5);
        let c = servo.command(&k, &HOME, &target, Some(&yawed), None);
        assert!(norm(&c.translation) > 0.1, "{c:?}");
    }

    #[test]
    fn extra_motion_uses_only_the_speed_the_base_leaves_free() {
        let limits = [1.0; ARM_DOF];
        let base = [0.9, -0.9, 0.0, 0.5, 0.0, 0.0];
        // Joint 0 has 0.1 left upwards: the extra is scaled to fit it, and the base is kept.
        let extra = [0.2, 0.0, 0.4, 0.0, 0.0, 0.0];
        let v = add_within_limits(&base, &extra, &limits, 1.0);
        assert!(
            (v[0] - 1.0).abs() < 1e-12 && (v[2] - 0.2).abs() < 1e-12,
            "{v:?}"
        );
        assert_eq!((v[1], v[3]), (-0.9, 0.5));
        // Against the base's direction there is up to twice the limit of room.
        let v = add_within_limits(&base, &[-0.5, 0.5, 0.0, 0.0, 0.0, 0.0], &limits, 1.0);
        assert!(
            (v[0] - 0.4).abs() < 1e-12 && (v[1] + 0.4).abs() < 1e-12,
            "{v:?}"
        );
        // No room at all: the base alone; at half speed the limit is halved.
        let v = add_within_limits(&[0.5; ARM_DOF], &[0.1; ARM_DOF], &limits, 0.5);
        assert_eq!(v, [0.5; ARM_DOF]);
    }
}
