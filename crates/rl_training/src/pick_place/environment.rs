//! The whole pick-and-place as an RL environment on the kinematic arm: the joint
//! velocities and the gripper action in, the [`observation`] out, the composite reward of
//! [`PickPlaceTaskConfig`], the gripper and the contacts emulated as
//! [`gripper`](super::gripper) describes, and the arm's whole body against the layout's
//! obstacles from the collision model (what the policy sees of them, and their contacts).

use std::sync::Arc;

use arm_cell::collision_objects;
use arm_model::collision::{ArmBody, AttachedObject, CollisionChecker};
use arm_model::{JointVector, RobotModel, ARM_DOF};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use sim_node::{ArmBackend, KinematicArmBackend};

use super::gripper::{Aabb, BlockGeometry, CloseOutcome, EmulatedGripper};
use super::layout::{obstacle_scene, LayoutPool, PickPlaceLayout};
use rl_planner::policy::{joint_velocities, PICK_PLACE_ACTION_SIZE, PICK_PLACE_OBSERVATION_SIZE};

use super::observation::{goal_distance, nearest_obstacles, observation, Nearest, TaskState};
use super::task::{Phase, PickPlaceTaskConfig, StepEvents};
use crate::environment::{Environment, StepResult};
use crate::rng::Rng;

/// How an episode is going or how it ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EpisodeOutcome {
    Running,
    /// Released over the bin: success.
    Placed,
    /// Released elsewhere.
    Dropped,
    /// The gripper, the held block or the wrist met the table.
    HitTable,
    /// ... or a bin wall.
    HitBin,
    /// Pads or gripper body overlapped the free block (physics would shove it).
    KnockedBlock,
    /// A link, the gripper or the held block met a pillar, another block or bin, or the
    /// bin's wall (the collision model's contact).
    HitObstacle,
    /// The step limit.
    TimeLimit,
}

impl EpisodeOutcome {
    pub fn as_str(&self) -> &'static str {
        match self {
            EpisodeOutcome::Running => "running",
            EpisodeOutcome::Placed => "placed",
            EpisodeOutcome::Dropped => "dropped",
            EpisodeOutcome::HitTable => "hit_table",
            EpisodeOutcome::HitBin => "hit_bin",
            EpisodeOutcome::KnockedBlock => "knocked_block",
            EpisodeOutcome::HitObstacle => "hit_obstacle",
            EpisodeOutcome::TimeLimit => "time_limit",
        }
    }
}

/// The five boxes of an open bin (floor and walls) around its centre, unrotated.
pub fn bin_walls(config: &PickPlaceTaskConfig, centre: &Point3<f64>) -> [Aabb; 5] {
    let h = Vector3::from(config.bin_size) * 0.5;
    let t = config.bin_wall;
    let c = centre.coords;
    let at = |dx: f64, dy: f64, dz: f64, half: [f64; 3]| {
        Aabb::centred(c + Vector3::new(dx, dy, dz), Vector3::from(half))
    };
    [
        at(0.0, 0.0, -h.z + t / 2.0, [h.x, h.y, t / 2.0]),
        at(h.x - t / 2.0, 0.0, 0.0, [t / 2.0, h.y, h.z]),
        at(-h.x + t / 2.0, 0.0, 0.0, [t / 2.0, h.y, h.z]),
        at(0.0, h.y - t / 2.0, 0.0, [h.x - t, t / 2.0, h.z]),
        at(0.0, -h.y + t / 2.0, 0.0, [h.x - t, t / 2.0, h.z]),
    ]
}

/// A held block just grasped off the table sits on it; only pressing it into the table
/// (m) counts as a collision.
const HELD_BLOCK_TABLE_TOLERANCE: f64 = 0.005;

/// Gravity on a released block (m/s²): SimWorld's `PhysicsConfig::gravity`.
const GRAVITY: f64 = 9.81;

/// Wrist links kept this far above the table (m): the largest link radius (URDF).
const LINK_CLEARANCE: f64 = 0.06;

/// The body this near an obstacle counts as touching it (m): physics' contacts start a
/// little before the shapes meet.
const OBSTACLE_CONTACT: f64 = 0.002;

/// Starts must keep this far from every obstacle (m) ...
const START_CLEARANCE: f64 = 0.01;
/// ... or training draws another, this many times at most.
const START_DRAWS: usize = 10;

/// Name of the held block in the collision model.
const HELD_BLOCK: &str = "held_block";

pub struct PickPlaceEnv {
    pub backend: KinematicArmBackend,
    config: Arc<PickPlaceTaskConfig>,
    pool: Arc<LayoutPool>,
    velocity_limits: JointVector,
    gripper: EmulatedGripper,
    block: BlockGeometry,
    bin: Point3<f64>,
    walls: [Aabb; 5],
    /// The arm's body against the layout's obstacles, and its nearest ones now.
    checker: CollisionChecker,
    nearest: Nearest,
    /// Velocity of the block over the last step (m/s): a released block flies on with it.
    block_velocity: Vector3<f64>,
    steps: usize,
    outcome: EpisodeOutcome,
    grasped: bool,
    rng: Rng,
}

impl PickPlaceEnv {
    /// The kinematic arm of `model` with the task's acceleration limit and its collision
    /// model.
    pub fn new(
        model: &RobotModel,
        config: Arc<PickPlaceTaskConfig>,
        pool: Arc<LayoutPool>,
        rng: Rng,
    ) -> Self {
        assert!(pool.is_usable(), "the layout pool is empty");
        let mut backend = KinematicArmBackend::new(model);
        backend
            .arm_mut()
            .set_acceleration_limits([config.acceleration_limit; ARM_DOF])
            .expect("PickPlaceTaskConfig::problem checks the acceleration limit");
        let velocity_limits = backend.joint_limits().map(|l| l.velocity);
        let half = Vector3::repeat(0.5 * config.block_size);
        let mut env = PickPlaceEnv {
            backend,
            velocity_limits,
            gripper: EmulatedGripper::default(),
            block: BlockGeometry {
                pose: Isometry3::identity(),
                half,
            },
            bin: Point3::origin(),
            walls: bin_walls(&config, &Point3::origin()),
            checker: CollisionChecker::new(
                ArmBody::new(model).expect("the robot model has its collision shapes"),
            ),
            nearest: [None; 3],
            block_velocity: Vector3::zeros(),
            config,
            pool,
            steps: 0,
            outcome: EpisodeOutcome::Running,
            grasped: false,
            rng,
        };
        Environment::reset(&mut env);
        env
    }

    pub fn config(&self) -> &PickPlaceTaskConfig {
        &self.config
    }

    pub fn outcome(&self) -> EpisodeOutcome {
        self.outcome
    }

    /// Whether the block was grasped in this episode.
    pub fn grasped(&self) -> bool {
        self.grasped
    }

    pub fn block_position(&self) -> Point3<f64> {
        Point3::from(self.block.pose.translation.vector)
    }

    pub fn gripper(&self) -> &EmulatedGripper {
        &self.gripper
    }

    pub fn state(&self) -> TaskState {
        TaskState {
            q: self.backend.joint_positions(),
            qdot: self.backend.joint_velocities(),
            tcp: self.backend.tcp_pose(),
            block: self.block_position(),
            bin: self.bin,
            closed: self.gripper.is_closed(),
            holding: self.gripper.is_holding(),
            nearest: self.nearest,
        }
    }

    /// Whether the episode starts clear of every obstacle.
    pub fn starts_clear(&self) -> bool {
        self.nearest
            .iter()
            .flatten()
            .all(|n| n.distance >= START_CLEARANCE)
    }

    fn update_nearest(&mut self) {
        self.nearest = nearest_obstacles(
            &self.checker,
            &self.backend.joint_positions(),
            self.gripper.finger(),
        );
    }

    /// The block in the fingers joins the arm's body.
    fn attach_block(&mut self, tcp: &Isometry3<f64>) {
        let held = self.gripper.held_pose(tcp).unwrap_or(self.block.pose);
        self.checker.set_held(Some(&AttachedObject {
            name: HELD_BLOCK.into(),
            tcp_to_object: tcp.inverse() * held,
            half_extents: self.block.half,
        }));
    }

    pub fn observation(&self) -> [f32; PICK_PLACE_OBSERVATION_SIZE] {
        observation(&self.config, &self.state())
    }

    /// A release of the block at `pose` counts as a placement: over the bin's floor,
    /// above its rim, not too high, and landing over the floor too: in physics the
    /// released block keeps the velocity it had in the gripper and falls ballistically.
    fn is_placement(&self, pose: &Isometry3<f64>) -> bool {
        let start = pose.translation.vector;
        let floor = self.bin.z - 0.5 * self.config.bin_size[2] + self.config.bin_wall;
        let drop = (start.z - 0.5 * self.config.block_size - floor).max(0.0);
        let vz = self.block_velocity.z;
        let fall_time = (vz + (vz * vz + 2.0 * GRAVITY * drop).sqrt()) / GRAVITY;
        let landing = start + self.block_velocity * fall_time;
        let tol = self.config.place_tolerance;
        let lands = (landing.x - self.bin.x).abs() <= tol && (landing.y - self.bin.y).abs() <= tol;
        lands && self.is_release_pose(pose)
    }

    fn is_release_pose(&self, pose: &Isometry3<f64>) -> bool {
        let c = pose.translation.vector;
        let bottom = BlockGeometry {
            pose: *pose,
            half: self.block.half,
        }
        .world_aabb()
        .min
        .z;
        let rim = self.config.bin_top(self.bin.z);
        let tol = self.config.place_tolerance;
        (c.x - self.bin.x).abs() <= tol
            && (c.y - self.bin.y).abs() <= tol
            && bottom >= rim
            && bottom <= rim + self.config.release_max_height
    }

    /// The contact check after a step: what, if anything, the arm ran into.
    fn contact(&self, tcp: &Isometry3<f64>) -> Option<EpisodeOutcome> {
        let gripper = EmulatedGripper::world_aabb(tcp);
        let held = self.gripper.is_holding().then(|| self.block.world_aabb());
        if gripper.min.z < 0.0 || held.is_some_and(|b| b.min.z < -HELD_BLOCK_TABLE_TOLERANCE) {
            return Some(EpisodeOutcome::HitTable);
        }
        let mut boxes = vec![gripper];
        boxes.extend(held);
        if boxes
            .iter()
            .any(|b| self.walls.iter().any(|w| w.overlaps(b)))
        {
            return Some(EpisodeOutcome::HitBin);
        }
        let frames = self
            .backend
            .kinematics()
            .link_frames(&self.backend.joint_positions());
        let bin_zone = Aabb::centred(
            self.bin.coords,
            Vector3::from(self.config.bin_size) * 0.5 + Vector3::repeat(LINK_CLEARANCE),
        );
        for f in &frames[2..] {
            let p = f.translation.vector;
            if p.z < LINK_CLEARANCE {
                return Some(EpisodeOutcome::HitTable);
            }
            if bin_zone.contains(&p) {
                return Some(EpisodeOutcome::HitBin);
            }
        }
        if !self.gripper.is_holding() && self.gripper.knocks(tcp, &self.block) {
            return Some(EpisodeOutcome::KnockedBlock);
        }
        if self
            .nearest
            .iter()
            .flatten()
            .any(|n| n.distance < OBSTACLE_CONTACT)
        {
            return Some(EpisodeOutcome::HitObstacle);
        }
        None
    }
}

/// How a pick-and-place episode ended, and whether it had grasped the block.
pub type PickPlaceEnding = (EpisodeOutcome, bool);

impl Environment for PickPlaceEnv {
    type Episode = PickPlaceLayout;
    type Ending = PickPlaceEnding;
    const OBSERVATION_SIZE: usize = PICK_PLACE_OBSERVATION_SIZE;
    const ACTION_SIZE: usize = PICK_PLACE_ACTION_SIZE;

    fn reset(&mut self) {
        // A start inside a pillar teaches nothing: draw again (a few times at most).
        for _ in 0..START_DRAWS {
            let layout =
                self.pool
                    .draw_training(&self.config, self.backend.joint_limits(), &mut self.rng);
            self.reset_to(&layout);
            if self.starts_clear() {
                break;
            }
        }
    }

    fn reset_to(&mut self, layout: &PickPlaceLayout) {
        self.backend
            .reset(&layout.start)
            .expect("start poses come from within the joint limits");
        self.gripper = EmulatedGripper::default();
        self.block.pose = Isometry3::from_parts(
            Translation3::from(layout.block.coords),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), layout.block_yaw),
        );
        self.bin = layout.bin;
        self.walls = bin_walls(&self.config, &self.bin);
        self.checker.set_held(None);
        self.checker
            .set_objects(&collision_objects(&obstacle_scene(&self.config, layout)));
        if layout.holding {
            // In the closed fingers, centred on the TCP.
            let tcp = self.backend.tcp_pose();
            self.block.pose = tcp;
            self.gripper.close(&tcp, &self.block);
            self.attach_block(&tcp);
        } else if layout.closed {
            let tcp = self.backend.tcp_pose();
            if self.gripper.close(&tcp, &self.block) == CloseOutcome::Grasped {
                self.attach_block(&tcp);
            }
        }
        self.update_nearest();
        self.steps = 0;
        self.outcome = EpisodeOutcome::Running;
        self.grasped = false;
    }

    fn observe(&self, out: &mut [f32]) {
        out.copy_from_slice(&self.observation());
    }

    fn step(&mut self, action: &[f32]) -> StepResult {
        let c = Arc::clone(&self.config);
        let before = self.state();
        let phase = before.phase();
        let mut events = StepEvents {
            distance_before: goal_distance(&c, &before),
            ..Default::default()
        };
        let g = action.get(ARM_DOF).copied().unwrap_or(0.0) as f64;
        let g = if g.is_finite() { g } else { 0.0 };
        self.steps += 1;
        if g > c.close_threshold && !self.gripper.is_closed() {
            match self.gripper.close(&before.tcp, &self.block) {
                CloseOutcome::Grasped => {
                    events.grasped = true;
                    self.grasped = true;
                    self.attach_block(&before.tcp);
                }
                CloseOutcome::Empty => events.empty_close = true,
                CloseOutcome::AlreadyHolding => {}
            }
        } else if g < c.open_threshold && self.gripper.is_closed() {
            let held = self.gripper.held_pose(&before.tcp);
            if self.gripper.open() {
                // The episode ends at the release: physics takes it from here.
                let pose = held.expect("a released block was held");
                self.block.pose = pose;
                events.placed = self.is_placement(&pose);
                events.failed = !events.placed;
                events.distance_after = events.distance_before;
                events.tilt_cost = 1.0 + (before.tcp.rotation * Vector3::z()).z;
                self.outcome = if events.placed {
                    EpisodeOutcome::Placed
                } else {
                    EpisodeOutcome::Dropped
                };
                return StepResult {
                    reward: c.reward(phase, &events),
                    terminated: true,
                    truncated: false,
                    success: events.placed,
                    distance: events.distance_before,
                };
            }
        }
        let cmd = joint_velocities(action, &self.velocity_limits, c.action_scale);
        self.backend.advance(&cmd, c.dt());
        self.gripper.advance(c.dt());
        let tcp = self.backend.tcp_pose();
        if let Some(pose) = self.gripper.held_pose(&tcp) {
            self.block_velocity =
                (pose.translation.vector - self.block.pose.translation.vector) / c.dt();
            self.block.pose = pose;
        }
        self.update_nearest();
        let contact = self.contact(&tcp);
        events.failed = contact.is_some();
        events.phase_changed = events.grasped;
        let after = self.state();
        let in_phase = TaskState {
            holding: phase == Phase::Place,
            ..after
        };
        events.distance_after = goal_distance(&c, &in_phase);
        events.tilt_cost = 1.0 + (tcp.rotation * Vector3::z()).z;
        let truncated = contact.is_none() && self.steps >= c.max_steps;
        self.outcome = match contact {
            Some(o) => o,
            None if truncated => EpisodeOutcome::TimeLimit,
            None => EpisodeOutcome::Running,
        };
        StepResult {
            reward: c.reward(phase, &events),
            terminated: contact.is_some(),
            truncated,
            success: false,
            distance: goal_distance(&c, &after),
        }
    }

    fn ending(&self) -> PickPlaceEnding {
        (self.outcome, self.grasped)
    }

    fn tcp_position(&self) -> Point3<f64> {
        self.backend.tcp_position()
    }

    fn dt(&self) -> f64 {
        self.config.dt()
    }
}
