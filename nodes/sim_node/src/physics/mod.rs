//! The GBT-C5A in rapier3d physics, in a world built from a [`Scene`].
//!
//! The arm is a reduced-coordinate multibody loaded from the URDF with a fixed root and no
//! gravity on its links (the real controller compensates gravity). Each arm joint is a
//! velocity motor whose force is capped by the joint's effort limit; commands are clamped to
//! the velocity limits and cut so no joint passes a position limit. Blocks are dynamic
//! bodies under gravity; the table, bins and obstacles are static. A grasp welds the block
//! to the TCP with a fixed joint (friction grasps slip at RL control rates), so a held block
//! follows the whole carry.
//!
//! State is snapshotted by cloning rapier's sets and restored by cloning them back, not by
//! rebuilding the world.

mod build;
mod convert;
mod gripper;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use nalgebra::Isometry3;
use rapier3d::prelude::*;
use thiserror::Error;

use arm_cell::{ObjectKind, Scene, SceneError, SceneObject, HOME};
use arm_model::{
    JointLimits, JointVector, MotionError, RobotModel, RobotModelError, StepOutcome, ARM_DOF,
};

use crate::arm_backend::{ArmBackend, GraspOutcome, GripperState, DEFAULT_GRASP_HALF_EXTENTS};

pub use convert::{isometry_from_pose, pose_from_isometry};

#[derive(Debug, Error)]
pub enum PhysicsError {
    #[error("{source_name}: rapier cannot load the URDF: {message}")]
    Urdf {
        source_name: String,
        message: String,
    },
    #[error("{source_name}: the URDF has no joint `{joint}` that the robot model expects")]
    MissingJoint { source_name: String, joint: String },
    #[error(transparent)]
    Model(#[from] RobotModelError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("physics configuration: {0}")]
    Config(String),
    #[error("initial configuration: {0}")]
    Home(#[from] MotionError),
}

/// Tuning of the physics world. The defaults are the values measured to work
/// (docs/ARCHITECTURE.md, "Physics").
#[derive(Clone, Debug, PartialEq)]
pub struct PhysicsConfig {
    /// Physics step (s).
    pub dt: f64,
    /// Gravity along −z (m/s²), for the objects; the arm is compensated.
    pub gravity: f64,
    /// Velocity-motor gain; ≈ 1e5 makes the motor a stiff velocity constraint bounded by
    /// the effort limit.
    pub motor_gain: f64,
    /// Density of blocks (kg/m³); 600 is wood, a 4 cm block is then 38 g.
    pub block_density: f64,
    pub friction: f64,
    /// Box around the TCP (half extents in the TCP frame, m) that a block's centre must be
    /// in for a close to grasp it.
    pub grasp_half_extents: [f64; 3],
    /// Finger joint position when open (m; 0.04 is fully open, 82 mm between the pads).
    pub finger_open: f64,
    /// An arm contact point closer than this counts as a collision (m). rapier stops bodies
    /// at its speculative contacts, a little before they touch, so an arm pushed against
    /// something can stay ≈ 1–2 mm off it.
    pub contact_distance: f64,
    /// Where the arm starts and where the initial snapshot holds it.
    pub initial_q: JointVector,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            dt: 1.0 / 240.0,
            gravity: 9.81,
            motor_gain: 1e5,
            block_density: 600.0,
            friction: 0.7,
            grasp_half_extents: DEFAULT_GRASP_HALF_EXTENTS,
            finger_open: 0.04,
            contact_distance: 2e-3,
            initial_q: HOME,
        }
    }
}

impl PhysicsConfig {
    fn problem(&self) -> Option<String> {
        let positive = [
            ("dt", self.dt),
            ("motor_gain", self.motor_gain),
            ("block_density", self.block_density),
        ];
        if let Some((name, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Some(format!("{name} = {v} must be finite and positive"));
        }
        let non_negative = [
            ("gravity", self.gravity),
            ("friction", self.friction),
            ("finger_open", self.finger_open),
        ];
        if let Some((name, v)) = non_negative
            .iter()
            .find(|(_, v)| !(v.is_finite() && *v >= 0.0))
        {
            return Some(format!("{name} = {v} must be finite and non-negative"));
        }
        if !self.contact_distance.is_finite() {
            return Some(format!(
                "contact_distance = {} must be finite",
                self.contact_distance
            ));
        }
        if self
            .grasp_half_extents
            .iter()
            .any(|v| !(v.is_finite() && *v > 0.0))
        {
            return Some(format!(
                "grasp_half_extents {:?} must be finite and positive",
                self.grasp_half_extents
            ));
        }
        None
    }
}

/// Everything rapier steps. Cloned whole for a snapshot, so contacts, warm-start impulses
/// and sleep state come back too and a restored world continues exactly as before.
#[derive(Clone)]
struct RapierState {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    ccd: CCDSolver,
}

/// Where the arm lives in the rapier sets; fixed after construction.
#[derive(Clone, Debug)]
struct ArmLayout {
    multibody: MultibodyIndex,
    /// Multibody link id and generalized-coordinate index of each arm joint.
    joint_links: [usize; ARM_DOF],
    joint_dofs: [usize; ARM_DOF],
    finger_links: Vec<usize>,
    finger_limits: Vec<JointLimits>,
    ndofs: usize,
    flange_body: RigidBodyHandle,
    tcp_body: RigidBodyHandle,
    /// Every arm collider with the name of its link.
    colliders: Vec<(ColliderHandle, String)>,
}

#[derive(Clone, Debug)]
struct WorldObject {
    spec: SceneObject,
    body: RigidBodyHandle,
    colliders: Vec<ColliderHandle>,
}

/// The held block: its index in `objects` and the weld.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Weld {
    object: usize,
    joint: ImpulseJointHandle,
}

/// A saved state of the whole world; restore it with [`SimWorld::restore`].
#[derive(Clone)]
pub struct PhysicsSnapshot {
    rapier: RapierState,
    time: f64,
    steps: u64,
    closed: bool,
    weld: Option<Weld>,
}

/// A contact of an arm or gripper link with a scene object.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmContact {
    pub link: String,
    pub object_id: String,
    pub kind: ObjectKind,
    /// Signed distance of the deepest contact point (m, negative = overlapping).
    pub distance: f64,
}

/// The arm and its scene in rapier physics.
pub struct SimWorld {
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    gravity: Vector,
    rapier: RapierState,
    arm: ArmLayout,
    limits: [JointLimits; ARM_DOF],
    objects: Vec<WorldObject>,
    config: PhysicsConfig,
    time: f64,
    steps: u64,
    closed: bool,
    weld: Option<Weld>,
    /// The world as built, arm at `config.initial_q`: what `reset` returns to.
    initial: Arc<PhysicsSnapshot>,
    /// Scratch for `apply_displacements`, so resets do not allocate.
    displacement: Vec<Real>,
}

impl SimWorld {
    /// Builds the world from URDF text (for rapier's bodies and colliders), the robot model
    /// parsed from it (whose limits, possibly overridden from parameters, are the ones
    /// enforced) and a scene.
    pub fn new(
        urdf_xml: &str,
        urdf_source_name: &str,
        model: &RobotModel,
        scene: &Scene,
        config: PhysicsConfig,
    ) -> Result<Self, PhysicsError> {
        if let Some(problem) = config.problem() {
            return Err(PhysicsError::Config(problem));
        }
        build::build_world(urdf_xml, urdf_source_name, model, scene, config)
    }

    /// Loads the URDF and the scene file.
    pub fn from_files(
        urdf_path: impl AsRef<Path>,
        scene_path: impl AsRef<Path>,
        config: PhysicsConfig,
    ) -> Result<Self, PhysicsError> {
        let urdf_path = urdf_path.as_ref();
        let source_name = urdf_path.display().to_string();
        let xml = std::fs::read_to_string(urdf_path).map_err(|e| PhysicsError::Urdf {
            source_name: source_name.clone(),
            message: e.to_string(),
        })?;
        let model = RobotModel::from_urdf_str(
            &xml,
            &source_name,
            arm_model::BASE_LINK,
            arm_model::TCP_LINK,
        )?;
        let scene = Scene::from_yaml_file(scene_path)?;
        Self::new(&xml, &source_name, &model, &scene, config)
    }

    pub fn config(&self) -> &PhysicsConfig {
        &self.config
    }

    pub fn physics_dt(&self) -> f64 {
        self.params.dt as f64
    }

    pub fn joint_limits(&self) -> &[JointLimits; ARM_DOF] {
        &self.limits
    }

    /// Simulated time since the last reset or restore point (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Physics steps since the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    fn multibody(&self) -> &Multibody {
        self.rapier
            .multibody_joints
            .get_multibody(self.arm.multibody)
            .expect("the arm multibody exists for the world's lifetime")
    }

    pub fn joint_positions(&self) -> JointVector {
        let mb = self.multibody();
        std::array::from_fn(|i| {
            let link = mb.link(self.arm.joint_links[i]).expect("arm link");
            // Revolute joints keep their angle in the AngX slot of the spatial coordinates.
            link.joint().coords()[3] as f64
        })
    }

    pub fn joint_velocities(&self) -> JointVector {
        let v = self.multibody().generalized_velocity();
        std::array::from_fn(|i| v[self.arm.joint_dofs[i]] as f64)
    }

    /// Finger joint positions (m), left first.
    pub fn finger_positions(&self) -> Vec<f64> {
        let mb = self.multibody();
        self.arm
            .finger_links
            .iter()
            .map(|&l| mb.link(l).expect("finger link").joint().coords()[0] as f64)
            .collect()
    }

    /// TCP pose in the base frame, read from the physics body of the tcp link.
    pub fn tcp_pose(&self) -> Isometry3<f64> {
        isometry_from_pose(self.rapier.bodies[self.arm.tcp_body].position())
    }

    /// Flange (link6) pose in the base frame, from its physics body.
    pub fn flange_pose(&self) -> Isometry3<f64> {
        isometry_from_pose(self.rapier.bodies[self.arm.flange_body].position())
    }

    /// Pose of every scene object's centre (bins: their bounding box centre).
    pub fn object_poses(&self) -> BTreeMap<String, Isometry3<f64>> {
        self.objects
            .iter()
            .map(|o| (o.spec.id.clone(), self.body_pose(o.body)))
            .collect()
    }

    pub fn object_pose(&self, id: &str) -> Option<Isometry3<f64>> {
        let o = self.objects.iter().find(|o| o.spec.id == id)?;
        Some(self.body_pose(o.body))
    }

    /// The scene objects as built (ids, kinds, colours, sizes, initial poses).
    pub fn object_specs(&self) -> impl Iterator<Item = &SceneObject> {
        self.objects.iter().map(|o| &o.spec)
    }

    fn body_pose(&self, body: RigidBodyHandle) -> Isometry3<f64> {
        isometry_from_pose(self.rapier.bodies[body].position())
    }

    /// Advances one physics step with the commanded joint velocities (rad/s).
    ///
    /// Non-finite commands count as 0; commands are clamped to the velocity limits, then to
    /// the velocity that reaches a position limit within this step (so a joint at a limit
    /// gets no command further into it).
    #[allow(clippy::needless_range_loop)] // per-joint arrays and links, indexed alike
    pub fn step(&mut self, cmd: &JointVector) -> StepOutcome {
        let dt = self.params.dt as f64;
        let gain = self.config.motor_gain as Real;
        let mut outcome = StepOutcome::default();
        let mb = self
            .rapier
            .multibody_joints
            .get_multibody_mut_internal(self.arm.multibody)
            .expect("arm multibody");
        for i in 0..ARM_DOF {
            let limits = &self.limits[i];
            let vmax = limits.velocity;
            let c = if cmd[i].is_finite() { cmd[i] } else { 0.0 };
            let mut v = c.clamp(-vmax, vmax);
            if v != cmd[i] {
                outcome.velocity_clamped |= 1 << i;
            }
            let link = mb.link_mut(self.arm.joint_links[i]).expect("arm link");
            let q = link.joint.coords()[3] as f64;
            let (lo, hi) = ((limits.lower - q) / dt, (limits.upper - q) / dt);
            if v > hi || v < lo {
                v = v.clamp(lo.min(0.0), hi.max(0.0)).clamp(-vmax, vmax);
                outcome.position_limited |= 1 << i;
            }
            link.joint
                .data
                .set_motor_velocity(JointAxis::AngX, v as Real, gain);
        }
        let r = &mut self.rapier;
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut r.islands,
            &mut r.broad_phase,
            &mut r.narrow_phase,
            &mut r.bodies,
            &mut r.colliders,
            &mut r.impulse_joints,
            &mut r.multibody_joints,
            &mut r.soft_bodies,
            &mut r.ccd,
            &(),
            &(),
        );
        self.time += dt;
        self.steps += 1;
        outcome
    }

    /// Puts the arm at `q` at rest, the gripper open, and every object back at its scene
    /// pose: the initial snapshot is restored and the joints are moved to `q`.
    pub fn reset(&mut self, q: &JointVector) -> Result<(), MotionError> {
        self.check_configuration(q)?;
        // Shared, so restoring from it does not borrow self.
        let initial = Arc::clone(&self.initial);
        self.restore(&initial);
        self.set_arm_configuration(q);
        Ok(())
    }

    fn check_configuration(&self, q: &JointVector) -> Result<(), MotionError> {
        for (joint, (value, l)) in q.iter().zip(&self.limits).enumerate() {
            if !(l.contains(*value)) {
                return Err(MotionError::PositionOutOfLimits {
                    joint,
                    value: *value,
                    lower: l.lower,
                    upper: l.upper,
                });
            }
        }
        Ok(())
    }

    /// Moves the arm joints to `q` with zero velocity without stepping (the fingers keep
    /// their positions); link bodies follow at once.
    #[allow(clippy::needless_range_loop)] // per-joint arrays and links, indexed alike
    fn set_arm_configuration(&mut self, q: &JointVector) {
        let r = &mut self.rapier;
        let mb = r
            .multibody_joints
            .get_multibody_mut(self.arm.multibody)
            .expect("arm multibody");
        self.displacement.clear();
        self.displacement.resize(self.arm.ndofs, 0.0);
        for i in 0..ARM_DOF {
            let current = mb
                .link(self.arm.joint_links[i])
                .expect("arm link")
                .joint()
                .coords()[3];
            self.displacement[self.arm.joint_dofs[i]] = q[i] as Real - current;
        }
        mb.apply_displacements(&self.displacement);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&r.bodies, false);
        mb.update_rigid_bodies(&mut r.bodies, true);
        for (handle, _) in &self.arm.colliders {
            // Wake the arm so the next step sees the new poses even after a long rest.
            if let Some(parent) = r.colliders[*handle].parent() {
                if let Some(b) = r.bodies.get_mut(parent) {
                    b.wake_up(true);
                }
            }
        }
    }

    /// The whole world's state.
    pub fn snapshot(&self) -> PhysicsSnapshot {
        PhysicsSnapshot {
            rapier: self.rapier.clone(),
            time: self.time,
            steps: self.steps,
            closed: self.closed,
            weld: self.weld,
        }
    }

    /// Returns to a snapshot of this world: bodies, joints, contacts, the grasp and time.
    pub fn restore(&mut self, snapshot: &PhysicsSnapshot) {
        self.rapier.clone_from(&snapshot.rapier);
        // The pipeline memoises joint and contact selections by epoch counters that the
        // restored sets rewind, so its caches could match stale data: start a fresh one.
        self.pipeline = PhysicsPipeline::new();
        self.time = snapshot.time;
        self.steps = snapshot.steps;
        self.closed = snapshot.closed;
        self.weld = snapshot.weld;
    }

    /// Contacts of the arm's and gripper's links with scene objects, as of the last step.
    /// The held block is not reported (touching it is the point of holding it).
    pub fn arm_collisions(&self) -> Vec<ArmContact> {
        let mut contacts = Vec::new();
        let held = self.weld.map(|w| w.object);
        for (handle, link) in &self.arm.colliders {
            for pair in self.rapier.narrow_phase.contact_pairs_with(*handle) {
                if !pair.has_any_active_contact() {
                    continue;
                }
                let other = if pair.collider1 == *handle {
                    pair.collider2
                } else {
                    pair.collider1
                };
                let Some(object) = build::object_index(&self.rapier.colliders[other]) else {
                    continue;
                };
                if Some(object) == held {
                    continue;
                }
                let Some((_, deepest)) = pair.find_deepest_contact() else {
                    continue;
                };
                let distance = deepest.dist as f64;
                if distance > self.config.contact_distance {
                    continue;
                }
                let spec = &self.objects[object].spec;
                contacts.push(ArmContact {
                    link: link.clone(),
                    object_id: spec.id.clone(),
                    kind: spec.kind,
                    distance,
                });
            }
        }
        contacts
    }

    /// Whether an arm link touches the table, an obstacle or a bin (the success check's
    /// "no collision"). Blocks are left out: nudging a block is not a crash.
    pub fn arm_in_collision(&self) -> bool {
        self.arm_collisions()
            .iter()
            .any(|c| c.kind != ObjectKind::Block)
    }

    pub fn gripper_state(&self) -> GripperState {
        if self.closed {
            GripperState::Closed {
                holding: self.weld.map(|w| self.objects[w.object].spec.id.clone()),
            }
        } else {
            GripperState::Open
        }
    }
}

impl ArmBackend for SimWorld {
    fn joint_limits(&self) -> &[JointLimits; ARM_DOF] {
        &self.limits
    }

    fn reset(&mut self, q: &JointVector) -> Result<(), MotionError> {
        SimWorld::reset(self, q)
    }

    /// Runs ceil(dt / physics dt) equal substeps, so the time advanced is exactly `dt`.
    fn advance(&mut self, cmd: &JointVector, dt: f64) -> StepOutcome {
        let mut outcome = StepOutcome::default();
        if !(dt.is_finite() && dt > 0.0) {
            return outcome;
        }
        let physics_dt = self.config.dt;
        // The small slack keeps 1/60 over 1/240 at 4 substeps despite rounding.
        let n = ((dt / physics_dt) - 1e-9).ceil().max(1.0) as usize;
        let substep = (dt / n as f64) as Real;
        if self.params.dt != substep {
            self.params.dt = substep;
        }
        for _ in 0..n {
            let o = self.step(cmd);
            outcome.velocity_clamped |= o.velocity_clamped;
            outcome.position_limited |= o.position_limited;
        }
        outcome
    }

    fn joint_positions(&self) -> JointVector {
        SimWorld::joint_positions(self)
    }

    fn joint_velocities(&self) -> JointVector {
        SimWorld::joint_velocities(self)
    }

    fn tcp_pose(&self) -> Isometry3<f64> {
        SimWorld::tcp_pose(self)
    }

    fn close_gripper(&mut self) -> GraspOutcome {
        SimWorld::close_gripper(self)
    }

    fn open_gripper(&mut self) -> Option<String> {
        SimWorld::open_gripper(self)
    }

    fn gripper_state(&self) -> GripperState {
        SimWorld::gripper_state(self)
    }

    fn time(&self) -> f64 {
        self.time
    }
}
