//! Forward kinematics, the geometric Jacobian and damped-least-squares inverse kinematics
//! of the six-joint arm, on fixed-size nalgebra types so nothing allocates.

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, Unit, UnitQuaternion, Vector3, Vector6};
use thiserror::Error;

use crate::joint_limits::JointLimits;
use crate::robot_model::{JointKind, RobotModel, ARM_DOF};

/// Joint positions of the arm, base joint first (rad).
pub type JointVector = [f64; ARM_DOF];

/// The arm's kinematic structure, precomputed from a [`RobotModel`]: fixed joints are
/// folded into the origin of the next revolute joint (or into the flange-to-TCP offset),
/// so forward kinematics is six rigid transforms and six rotations.
#[derive(Clone, Debug)]
pub struct ArmKinematics {
    origins: [Isometry3<f64>; ARM_DOF],
    axes: [Unit<Vector3<f64>>; ARM_DOF],
    flange_to_tcp: Isometry3<f64>,
    limits: [JointLimits; ARM_DOF],
}

/// Flange and TCP poses in the base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmPose {
    pub flange: Isometry3<f64>,
    pub tcp: Isometry3<f64>,
}

impl ArmKinematics {
    pub fn new(model: &RobotModel) -> Self {
        let mut origins = [Isometry3::identity(); ARM_DOF];
        let mut axes = [Vector3::z_axis(); ARM_DOF];
        let mut pending = Isometry3::identity();
        let mut i = 0;
        for joint in model.chain() {
            match joint.kind {
                JointKind::Revolute => {
                    origins[i] = pending * joint.origin;
                    axes[i] = joint.axis;
                    pending = Isometry3::identity();
                    i += 1;
                }
                // RobotModel guarantees the chain holds only revolute and fixed joints.
                JointKind::Fixed | JointKind::Prismatic => pending *= joint.origin,
            }
        }
        Self {
            origins,
            axes,
            flange_to_tcp: pending,
            limits: model.arm_limits(),
        }
    }

    pub fn limits(&self) -> &[JointLimits; ARM_DOF] {
        &self.limits
    }

    /// The TCP relative to the flange (link6).
    pub fn flange_to_tcp(&self) -> &Isometry3<f64> {
        &self.flange_to_tcp
    }

    /// Frame of each arm joint's child link (joint `i` rotated by `q[i]`) in the base frame;
    /// the last one is the flange.
    pub fn link_frames(&self, q: &JointVector) -> [Isometry3<f64>; ARM_DOF] {
        let mut frames = [Isometry3::identity(); ARM_DOF];
        let mut t = Isometry3::identity();
        for i in 0..ARM_DOF {
            t = t
                * self.origins[i]
                * Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&self.axes[i], q[i]),
                );
            frames[i] = t;
        }
        frames
    }

    pub fn forward(&self, q: &JointVector) -> ArmPose {
        let flange = self.link_frames(q)[ARM_DOF - 1];
        ArmPose {
            flange,
            tcp: flange * self.flange_to_tcp,
        }
    }

    pub fn flange_pose(&self, q: &JointVector) -> Isometry3<f64> {
        self.forward(q).flange
    }

    pub fn tcp_pose(&self, q: &JointVector) -> Isometry3<f64> {
        self.forward(q).tcp
    }

    pub fn tcp_position(&self, q: &JointVector) -> Point3<f64> {
        Point3::from(self.tcp_pose(q).translation.vector)
    }

    /// Geometric Jacobian of the TCP in the base frame: rows 0..3 map joint rates to the
    /// TCP's linear velocity, rows 3..6 to its angular velocity.
    pub fn tcp_jacobian(&self, q: &JointVector) -> Matrix6<f64> {
        let frames = self.link_frames(q);
        let tcp = (frames[ARM_DOF - 1] * self.flange_to_tcp)
            .translation
            .vector;
        jacobian_from_frames(&frames, &self.axes, &tcp)
    }

    /// Damped-least-squares IK for a TCP position, optionally also aligning the TCP's z axis
    /// with `options.tool_z` (the rotation about that axis stays free unless
    /// `options.tool_x` fixes it too).
    ///
    /// Every iterate is clamped into the joint limits, so a returned solution is always
    /// within them. The seed is tried first, so the solution tends to stay near it; if that
    /// fails, deterministic pseudo-random restarts are tried.
    pub fn inverse_tcp_position(
        &self,
        target: &Point3<f64>,
        seed: &JointVector,
        options: &IkOptions,
    ) -> Result<IkSolution, IkError> {
        if !target.coords.iter().all(|v| v.is_finite()) {
            return Err(IkError::InvalidInput("target is not finite".into()));
        }
        if !seed.iter().all(|v| v.is_finite()) {
            return Err(IkError::InvalidInput("seed is not finite".into()));
        }
        if let Some(problem) = options.problem() {
            return Err(IkError::InvalidInput(problem));
        }
        let mut best = IkSolution {
            q: *seed,
            iterations: 0,
            position_error: f64::INFINITY,
            orientation_error: f64::INFINITY,
        };
        let mut rng = SplitMix64(0x5eed_a11e_b007_u64);
        let mut start = std::array::from_fn(|i| self.limits[i].clamp_position(seed[i]));
        let mut total_iterations = 0;
        for attempt in 0..=options.restarts {
            if attempt > 0 {
                start = self.random_configuration(&mut rng);
            }
            let result = self.solve_from(target, start, options);
            total_iterations += result.iterations;
            if result.converged(options) {
                return Ok(IkSolution {
                    iterations: total_iterations,
                    ..result
                });
            }
            if result.cost(options) < best.cost(options) {
                best = result;
            }
        }
        Err(IkError::NotConverged {
            position_error: best.position_error,
            orientation_error: best.orientation_error,
            iterations: total_iterations,
        })
    }

    fn solve_from(&self, target: &Point3<f64>, mut q: JointVector, o: &IkOptions) -> IkSolution {
        let lambda2 = o.damping * o.damping;
        let mut solution = IkSolution {
            q,
            iterations: 0,
            position_error: f64::INFINITY,
            orientation_error: 0.0,
        };
        for iteration in 0..=o.max_iterations {
            let frames = self.link_frames(&q);
            let tcp = frames[ARM_DOF - 1] * self.flange_to_tcp;
            let e_pos = target.coords - tcp.translation.vector;
            // Rotation vector taking the tool axis onto the wanted one: its length is the
            // sine of the angle between them, zero when aligned.
            // A whole orientation: the rotation vector still to go (the sum of the axes'
            // cross products would count the rotation about one axis twice and overshoot).
            let e_rot = match (&o.orientation, &o.tool_z) {
                (Some(want), _) => (want * tcp.rotation.inverse()).scaled_axis(),
                (None, Some(want)) => (tcp.rotation * Vector3::z()).cross(want),
                (None, None) => Vector3::zeros(),
            };
            solution = IkSolution {
                q,
                iterations: iteration,
                position_error: e_pos.norm(),
                orientation_error: e_rot.norm(),
            };
            if solution.converged(o) || iteration == o.max_iterations {
                break;
            }
            let mut jac = jacobian_from_frames(&frames, &self.axes, &tcp.translation.vector);
            if o.tool_z.is_none() && o.orientation.is_none() {
                // Position-only: zero angular rows leave them out of the solve exactly
                // (their block of J·Jᵀ + λ²I is λ²I and their error is zero).
                jac.fixed_rows_mut::<3>(3).fill(0.0);
            }
            // Cap the Cartesian step so far targets do not throw the linearisation away.
            let e_pos = cap_norm(e_pos, o.max_cartesian_step);
            let e = Vector6::new(e_pos.x, e_pos.y, e_pos.z, e_rot.x, e_rot.y, e_rot.z);
            let jjt = jac * jac.transpose() + Matrix6::identity() * lambda2;
            let Some(chol) = jjt.cholesky() else { break };
            let mut dq = jac.transpose() * chol.solve(&e);
            let largest = dq.amax();
            if largest > o.max_joint_step {
                dq *= o.max_joint_step / largest;
            }
            for i in 0..ARM_DOF {
                q[i] = self.limits[i].clamp_position(q[i] + dq[i]);
            }
        }
        solution
    }

    /// A start inside the limits; the ±2π joints are drawn from ±π because configurations
    /// a turn apart are kinematically the same.
    fn random_configuration(&self, rng: &mut SplitMix64) -> JointVector {
        std::array::from_fn(|i| {
            let l = &self.limits[i];
            let lo = l.lower.max(-std::f64::consts::PI);
            let hi = l.upper.min(std::f64::consts::PI);
            lo + (hi - lo) * rng.next_unit()
        })
    }
}

/// The tool's yaw: the heading of its x axis in the base frame's xy plane (rad, in
/// (−π, π]). With the tool pointing down this is its rotation about the vertical, which
/// sets where the fingers close and where the wrist's links are.
pub fn tool_yaw(pose: &Isometry3<f64>) -> f64 {
    let x = pose.rotation * Vector3::x();
    x.y.atan2(x.x)
}

/// The smallest signed rotation about the vertical from yaw `from` to yaw `to` (rad, in
/// [−π, π)).
pub fn yaw_difference(to: f64, from: f64) -> f64 {
    (to - from + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

fn jacobian_from_frames(
    frames: &[Isometry3<f64>; ARM_DOF],
    axes: &[Unit<Vector3<f64>>; ARM_DOF],
    point: &Vector3<f64>,
) -> Matrix6<f64> {
    let mut jac = Matrix6::zeros();
    for i in 0..ARM_DOF {
        // The joint axis is fixed in the child frame, so the rotated frame gives it too.
        let z = frames[i].rotation * axes[i].into_inner();
        let lin = z.cross(&(point - frames[i].translation.vector));
        jac.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
        jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
    }
    jac
}

fn cap_norm(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max {
        v * (max / n)
    } else {
        v
    }
}

/// Tuning of [`ArmKinematics::inverse_tcp_position`].
#[derive(Clone, Debug, PartialEq)]
pub struct IkOptions {
    /// Wanted direction of the TCP z axis in the base frame; `None` leaves it free.
    pub tool_z: Option<Unit<Vector3<f64>>>,
    /// Wanted orientation of the TCP in the base frame, the whole of it (a grasp that must
    /// meet a block's faces); when set, `tool_z` is not used.
    pub orientation: Option<UnitQuaternion<f64>>,
    /// Position tolerance (m).
    pub position_tolerance: f64,
    /// Tolerance on the sine of the tool-axis misalignment (≈ rad).
    pub orientation_tolerance: f64,
    /// Damping λ of J·Jᵀ + λ²I; keeps steps bounded near singularities.
    pub damping: f64,
    pub max_iterations: usize,
    /// Restarts from pseudo-random configurations after the seed fails.
    pub restarts: usize,
    /// Largest Cartesian error fed to one step (m).
    pub max_cartesian_step: f64,
    /// Largest joint change of one step (rad).
    pub max_joint_step: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            tool_z: None,
            orientation: None,
            position_tolerance: 1e-5,
            orientation_tolerance: 1e-4,
            damping: 0.05,
            max_iterations: 200,
            restarts: 16,
            max_cartesian_step: 0.1,
            max_joint_step: 0.3,
        }
    }
}

impl IkOptions {
    /// The usual pick-and-place constraint: the tool points straight down.
    pub fn pointing_down() -> Self {
        Self {
            tool_z: Some(-Vector3::z_axis()),
            ..Self::default()
        }
    }

    /// The tool's whole orientation fixed to `rotation` (base frame).
    pub fn oriented(rotation: &UnitQuaternion<f64>) -> Self {
        Self {
            orientation: Some(*rotation),
            ..Self::default()
        }
    }

    fn problem(&self) -> Option<String> {
        let positive = [
            ("position_tolerance", self.position_tolerance),
            ("orientation_tolerance", self.orientation_tolerance),
            ("damping", self.damping),
            ("max_cartesian_step", self.max_cartesian_step),
            ("max_joint_step", self.max_joint_step),
        ];
        positive
            .iter()
            .find(|(_, v)| !(v.is_finite() && *v > 0.0))
            .map(|(name, v)| format!("{name} = {v} must be finite and positive"))
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution {
    pub q: JointVector,
    /// Iterations spent, over all attempts.
    pub iterations: usize,
    pub position_error: f64,
    pub orientation_error: f64,
}

impl IkSolution {
    fn converged(&self, o: &IkOptions) -> bool {
        self.position_error <= o.position_tolerance
            && ((o.tool_z.is_none() && o.orientation.is_none())
                || self.orientation_error <= o.orientation_tolerance)
    }

    fn cost(&self, o: &IkOptions) -> f64 {
        self.position_error / o.position_tolerance
            + self.orientation_error / o.orientation_tolerance
    }
}

#[derive(Debug, Error, PartialEq)]
pub enum IkError {
    #[error("inverse kinematics did not converge in {iterations} iterations (best: position error {position_error:.3e} m, tool axis error {orientation_error:.3e}); the target may be out of reach")]
    NotConverged {
        position_error: f64,
        orientation_error: f64,
        iterations: usize,
    },
    #[error("inverse kinematics: {0}")]
    InvalidInput(String),
}

/// Tiny deterministic generator for IK restarts: reproducible results, no dependency.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn next_unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::project_urdf;

    fn kin() -> ArmKinematics {
        ArmKinematics::new(&RobotModel::from_urdf_file(project_urdf()).unwrap())
    }

    fn random_q(rng: &mut SplitMix64, k: &ArmKinematics) -> JointVector {
        k.random_configuration(rng)
    }

    #[test]
    fn flange_at_zero_matches_design() {
        let flange = kin().flange_pose(&[0.0; ARM_DOF]).translation.vector;
        let want = Vector3::new(0.810, 0.1946, 0.0547);
        assert!((flange - want).amax() < 1e-4, "flange at q=0: {flange:?}");
    }

    #[test]
    fn tcp_is_beyond_the_flange_along_its_z_axis() {
        let k = kin();
        for q in [[0.0; ARM_DOF], [0.3, -0.4, 1.1, 0.2, -0.7, 2.0]] {
            let pose = k.forward(&q);
            let offset = pose.tcp.translation.vector - pose.flange.translation.vector;
            let flange_z = pose.flange.rotation * Vector3::z();
            assert!((offset - flange_z * 0.125).norm() < 1e-12, "{offset:?}");
        }
    }

    #[test]
    fn the_chain_of_joint_transforms_ends_at_the_tcp_forward_kinematics_gives() {
        let model = RobotModel::from_urdf_file(project_urdf()).unwrap();
        let k = ArmKinematics::new(&model);
        let q = [0.4, 0.9, -1.2, 2.0, -0.5, 1.3];
        let mut i = 0;
        let mut t = Isometry3::identity();
        for joint in model.chain() {
            let position = if joint.kind == JointKind::Revolute {
                i += 1;
                q[i - 1]
            } else {
                0.0
            };
            t *= joint.transform(position);
        }
        let tcp = k.tcp_pose(&q);
        assert!((t.translation.vector - tcp.translation.vector).norm() < 1e-12);
        assert!(t.rotation.angle_to(&tcp.rotation) < 1e-12);
        // A finger slides along its axis.
        let finger = &model.gripper_joints()[0];
        let moved = finger.transform(0.01).translation.vector - finger.origin.translation.vector;
        assert!((moved.norm() - 0.01).abs() < 1e-12, "{moved:?}");
    }

    /// An independent FK: homogeneous matrices built straight from the URDF's rpy/xyz
    /// (Rz·Ry·Rx) and Rodrigues rotations, to check the Isometry chain with fixed joints.
    #[test]
    fn forward_kinematics_matches_a_matrix_chain() {
        let model = RobotModel::from_urdf_file(project_urdf()).unwrap();
        let k = ArmKinematics::new(&model);
        let q = [0.4, 0.9, -1.2, 2.0, -0.5, 1.3];
        let mut t = nalgebra::Matrix4::<f64>::identity();
        let mut i = 0;
        for joint in model.chain() {
            t *= joint.origin.to_homogeneous();
            if joint.kind == JointKind::Revolute {
                let r = nalgebra::Rotation3::from_axis_angle(&joint.axis, q[i]);
                t *= r.to_homogeneous();
                i += 1;
            }
        }
        let want = Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)]);
        assert!((k.tcp_position(&q).coords - want).norm() < 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let k = kin();
        let mut rng = SplitMix64(7);
        for _ in 0..10 {
            let q = random_q(&mut rng, &k);
            let jac = k.tcp_jacobian(&q);
            let h = 1e-6;
            for i in 0..ARM_DOF {
                let (mut qp, mut qm) = (q, q);
                qp[i] += h;
                qm[i] -= h;
                let (tp, tm) = (k.tcp_pose(&qp), k.tcp_pose(&qm));
                let lin = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
                let ang = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
                assert!(
                    (jac.fixed_view::<3, 1>(0, i) - lin).norm() < 1e-6,
                    "lin {i}"
                );
                assert!(
                    (jac.fixed_view::<3, 1>(3, i) - ang).norm() < 1e-6,
                    "ang {i}"
                );
            }
        }
    }

    #[test]
    fn ik_round_trips_random_reachable_configurations() {
        let k = kin();
        let mut rng = SplitMix64(42);
        let options = IkOptions::default();
        let seed = [0.0, 0.5, 1.0, 0.5, 0.0, 0.0];
        for n in 0..50 {
            let q_true = random_q(&mut rng, &k);
            let target = k.tcp_position(&q_true);
            let sol = k
                .inverse_tcp_position(&target, &seed, &options)
                .unwrap_or_else(|e| panic!("sample {n}, q = {q_true:?}: {e}"));
            // Check against FK again rather than trusting the reported error.
            let reached = k.tcp_position(&sol.q);
            assert!((reached - target).norm() < 1e-4, "sample {n}");
            for (q, l) in sol.q.iter().zip(k.limits()) {
                assert!(l.contains(*q), "sample {n}: {q} outside {l:?}");
            }
        }
    }

    #[test]
    fn ik_pointing_down_reaches_table_targets() {
        let k = kin();
        let options = IkOptions::pointing_down();
        let mut seed = [0.0, 0.5, 1.0, 0.5, 0.0, 0.0];
        for x in [0.3, 0.45, 0.6] {
            for y in [-0.3, 0.0, 0.3] {
                for z in [0.05, 0.2, 0.35] {
                    let target = Point3::new(x, y, z);
                    let sol = k
                        .inverse_tcp_position(&target, &seed, &options)
                        .unwrap_or_else(|e| panic!("{target:?}: {e}"));
                    let pose = k.tcp_pose(&sol.q);
                    assert!((Point3::from(pose.translation.vector) - target).norm() < 1e-4);
                    let tool_z = pose.rotation * Vector3::z();
                    assert!(tool_z.z < -0.9999, "{target:?}: tool z {tool_z:?}");
                    seed = sol.q;
                }
            }
        }
    }

    #[test]
    fn ik_with_a_whole_orientation_reaches_it() {
        let k = kin();
        let seed = [0.0, 0.5, 1.0, 0.5, 0.0, 0.0];
        let target = Point3::new(0.45, 0.1, 0.1);
        let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        for (yaw, tilt) in [
            (-2.5, 0.0),
            (-1.0, 0.2),
            (0.0, 0.0),
            (0.7, 0.35),
            (2.0, 0.1),
        ] {
            let want = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
                * down
                * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), tilt);
            let sol = k
                .inverse_tcp_position(&target, &seed, &IkOptions::oriented(&want))
                .unwrap_or_else(|e| panic!("yaw {yaw}, tilt {tilt}: {e}"));
            let pose = k.tcp_pose(&sol.q);
            assert!((Point3::from(pose.translation.vector) - target).norm() < 1e-4);
            assert!(
                pose.rotation.angle_to(&want) < 1e-3,
                "yaw {yaw}, tilt {tilt}"
            );
            let error = yaw_difference(tool_yaw(&pose), yaw);
            assert!(error.abs() < 1e-3, "yaw {yaw}: got {}", tool_yaw(&pose));
        }
    }

    #[test]
    fn ik_reports_unreachable_targets() {
        let k = kin();
        let options = IkOptions {
            restarts: 2,
            ..IkOptions::default()
        };
        let err = k
            .inverse_tcp_position(&Point3::new(2.0, 0.0, 0.5), &[0.0; ARM_DOF], &options)
            .unwrap_err();
        match err {
            // With the tool the arm reaches about 1.1 m from the shoulder; the target is 1.9 m.
            IkError::NotConverged { position_error, .. } => assert!(position_error > 0.5),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            k.inverse_tcp_position(&Point3::new(f64::NAN, 0.0, 0.0), &[0.0; 6], &options),
            Err(IkError::InvalidInput(_))
        ));
    }
}
