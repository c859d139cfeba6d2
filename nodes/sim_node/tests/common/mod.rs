//! Helpers shared by the sim_node integration tests.
#![allow(dead_code)] // each test binary uses a different subset

use arm_cell::Scene;
use arm_model::{ArmKinematics, IkOptions, JointVector, RobotModel, ARM_DOF};
use nalgebra::Point3;
use sim_node::{ArmBackend, PhysicsConfig, SimWorld};

pub fn model() -> RobotModel {
    RobotModel::from_urdf_file(arm_cell::AssetRoot::locate().unwrap().urdf()).unwrap()
}

pub fn kinematics() -> ArmKinematics {
    ArmKinematics::new(&model())
}

pub fn world_with(scene: &Scene, config: PhysicsConfig) -> SimWorld {
    let path = arm_cell::AssetRoot::locate().unwrap().urdf();
    let xml = std::fs::read_to_string(&path).unwrap();
    SimWorld::new(&xml, &path.display().to_string(), &model(), scene, config).unwrap()
}

pub fn default_world() -> SimWorld {
    SimWorld::from_files(
        arm_cell::AssetRoot::locate().unwrap().urdf(),
        arm_cell::AssetRoot::locate().unwrap().default_scene(),
        PhysicsConfig::default(),
    )
    .unwrap()
}

pub fn scene(name: &str) -> Scene {
    Scene::from_yaml_file(
        arm_cell::AssetRoot::locate()
            .unwrap()
            .scenes_dir()
            .join(name),
    )
    .unwrap()
}

/// Deterministic pseudo-random numbers (SplitMix64), so failures reproduce.
pub struct Rng(pub u64);

impl Rng {
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A configuration inside the limits; ±2π joints drawn from ±π.
    pub fn configuration(&mut self, k: &ArmKinematics) -> JointVector {
        std::array::from_fn(|i| {
            let l = &k.limits()[i];
            let lo = l.lower.max(-std::f64::consts::PI);
            let hi = l.upper.min(std::f64::consts::PI);
            lo + (hi - lo) * self.unit()
        })
    }
}

pub const CONTROL_DT: f64 = 1.0 / 60.0;

/// Joint-space P control at the 60 Hz control rate towards `goal` until every joint is
/// within `tol` rad (or `timeout` s pass). Returns whether it arrived.
pub fn move_joints(
    arm: &mut impl ArmBackend,
    goal: &JointVector,
    speed: f64,
    tol: f64,
    timeout: f64,
) -> bool {
    let gain = 5.0;
    let limits = *arm.joint_limits();
    let start = arm.time();
    while arm.time() - start < timeout {
        let q = arm.joint_positions();
        let err: JointVector = std::array::from_fn(|i| goal[i] - q[i]);
        if err.iter().all(|e| e.abs() < tol) {
            return true;
        }
        let cmd: JointVector =
            std::array::from_fn(|i| (gain * err[i]).clamp(-speed, speed) * limits[i].velocity);
        arm.advance(&cmd, CONTROL_DT);
    }
    let q = arm.joint_positions();
    eprintln!("move_joints timed out: q = {q:?}, goal = {goal:?}");
    false
}

/// Moves the TCP along a straight line (tool pointing down) through IK waypoints every
/// `step` m, each seeded from the last, so the joint path stays on one IK branch.
pub fn move_tcp_line(
    arm: &mut impl ArmBackend,
    k: &ArmKinematics,
    to: Point3<f64>,
    step: f64,
) -> JointVector {
    let from = arm.tcp_position();
    let n = (((to - from).norm() / step).ceil() as usize).max(1);
    let mut seed = arm.joint_positions();
    for s in 1..=n {
        let p = from + (to - from) * (s as f64 / n as f64);
        let sol = k
            .inverse_tcp_position(&p, &seed, &IkOptions::pointing_down())
            .unwrap_or_else(|e| panic!("IK for {p:?}: {e}"));
        let last = s == n;
        let tol = if last { 2e-4 } else { 2e-2 };
        assert!(
            move_joints(arm, &sol.q, 0.5, tol, 10.0),
            "did not reach waypoint {p:?}"
        );
        seed = sol.q;
    }
    seed
}

pub fn max_abs_diff(a: &[f64; ARM_DOF], b: &[f64; ARM_DOF]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
