//! One method on one scenario: the simulated arm exactly as sim_node runs it (the
//! [`SimExecutor`]: command checks, clamping, watchdog, rapier physics) without DDS,
//! stepped at the control rate, with the measurements every method is judged by.

use arm_cell::CollisionGuard;
use arm_cell::CommandError;
use arm_model::{JointVector, RobotModel, ARM_DOF};
use nalgebra::Point3;
use rl_planner::execution::JointFeedback;
use sim_node::{GripperState, PhysicsConfig, SimExecutor, SimWorld};

use crate::scenario::Scenario;

/// Control period (s): rl_planner's default rate, 60 Hz.
pub const CONTROL_DT: f64 = 1.0 / 60.0;

/// Arm contacts nearer than this are listed when a move gets stuck (m). rapier can hold
/// the arm still against an obstacle while reporting ≈ 1 cm of separation (cylinder
/// links), so a stuck move's report names what is near, not only what touches.
pub const NEAR_DISTANCE: f64 = 0.015;

/// sim_node's collision threshold ([`PhysicsConfig::contact_distance`]'s default).
fn collision_distance() -> f64 {
    PhysicsConfig::default().contact_distance
}

/// What the simulator recorded while a method ran.
#[derive(Clone, Debug, Default)]
pub struct Measurements {
    /// Tool-centre path (m) and simulated time (s) since the start.
    pub path_length: f64,
    pub elapsed: f64,
    /// Path and time when the block was let go (the task's end for every method).
    pub release: Option<(f64, f64)>,
    /// First contact of the arm with the table, a bin or an obstacle: "link touched object".
    pub collision: Option<String>,
    /// Commands the executor refused (a method must never send one).
    pub refused_commands: u64,
    /// When each plan step began (s), and the path so far then (m): where the time and the
    /// path go.
    pub step_starts: Vec<f64>,
    pub step_path_starts: Vec<f64>,
    /// Physics steps whose command the collision guard scaled down.
    pub guard_interventions: u64,
}

pub struct Trial {
    executor: SimExecutor,
    names: Vec<String>,
    physics_steps: usize,
    last_tcp: Point3<f64>,
    start: f64,
    pub measurements: Measurements,
}

#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    #[error("building the physics world: {0}")]
    World(#[from] sim_node::PhysicsError),
}

impl Trial {
    pub fn new(
        urdf_xml: &str,
        model: &RobotModel,
        scenario: &Scenario,
    ) -> Result<Self, TrialError> {
        // Contacts are reported out to NEAR_DISTANCE, for the diagnosis of stuck moves;
        // collisions are judged at sim_node's own threshold.
        let config = PhysicsConfig {
            contact_distance: NEAR_DISTANCE,
            ..PhysicsConfig::default()
        };
        let physics_steps = (CONTROL_DT / config.dt).round().max(1.0) as usize;
        let world = SimWorld::new(urdf_xml, "experiment", model, &scenario.scene, config)?;
        Ok(Self::from_world(world, model, physics_steps))
    }

    fn from_world(world: SimWorld, model: &RobotModel, physics_steps: usize) -> Self {
        let names: [String; ARM_DOF] = std::array::from_fn(|i| model.arm_joint(i).name.clone());
        let last_tcp = Point3::from(world.tcp_pose().translation.vector);
        let start = world.time();
        // sim_node's default watchdog (params/sim_node.yaml).
        let executor = SimExecutor::new(world, names.clone(), 0.1);
        Trial {
            executor,
            names: names.to_vec(),
            physics_steps,
            last_tcp,
            start,
            measurements: Measurements::default(),
        }
    }

    /// sim_node's collision guard on every command, as the graph runs the methods.
    pub fn set_guard(&mut self, guard: CollisionGuard) {
        self.executor.set_guard(guard);
    }

    pub fn world(&self) -> &SimWorld {
        self.executor.world()
    }

    pub fn time(&self) -> f64 {
        self.executor.time() - self.start
    }

    /// What rl_planner would read from /joint_states now.
    pub fn feedback(&self) -> JointFeedback {
        let w = self.executor.world();
        JointFeedback {
            q: w.joint_positions(),
            qdot: w.joint_velocities(),
            fingers: w.finger_positions(),
            time: self.time(),
        }
    }

    /// Marks the start of plan step `index` (methods that follow a plan call this).
    pub fn begin_step(&mut self, index: usize) {
        let t = self.time();
        let m = &mut self.measurements;
        while m.step_starts.len() <= index {
            m.step_starts.push(t);
            m.step_path_starts.push(m.path_length);
        }
    }

    /// A /joint_velocity_cmd as sim_node receives it.
    pub fn command(&mut self, velocity: &JointVector) -> Result<(), CommandError> {
        let r = self.executor.on_joint_velocity(&self.names, velocity);
        if r.is_err() {
            self.measurements.refused_commands += 1;
        }
        r
    }

    /// A /gripper_cmd. Opening while holding the block is the release.
    pub fn gripper(&mut self, close: bool) {
        let holding = matches!(
            self.executor.gripper_state(),
            GripperState::Closed { holding: Some(_) }
        );
        if !close && holding && self.measurements.release.is_none() {
            self.measurements.release =
                Some((self.measurements.path_length, self.measurements.elapsed));
        }
        self.executor.on_gripper(close);
        self.executor.drain_events();
    }

    /// One control period of physics with the last command.
    pub fn advance(&mut self) {
        for _ in 0..self.physics_steps {
            self.executor.step();
            if self.measurements.collision.is_none() {
                let w = self.executor.world();
                if let Some(c) = w.arm_collisions().into_iter().find(|c| {
                    c.kind != arm_cell::ObjectKind::Block && c.distance <= collision_distance()
                }) {
                    self.measurements.collision = Some(format!(
                        "{} touched {} in step {}",
                        c.link,
                        c.object_id,
                        self.measurements.step_starts.len()
                    ));
                }
            }
        }
        self.executor.drain_events();
        self.measurements.guard_interventions = self.executor.guard_interventions;
        let tcp = Point3::from(self.executor.world().tcp_pose().translation.vector);
        self.measurements.path_length += (tcp - self.last_tcp).norm();
        self.last_tcp = tcp;
        self.measurements.elapsed = self.time();
    }

    /// Lets the world come to rest with the arm commanded still (the block falls and
    /// settles); not counted in path or time.
    pub fn settle(&mut self, seconds: f64) {
        let saved = self.measurements.clone();
        let ticks = (seconds / CONTROL_DT).ceil() as usize;
        for _ in 0..ticks {
            let _ = self.command(&[0.0; ARM_DOF]);
            self.advance();
        }
        let collision = self.measurements.collision.clone();
        self.measurements = saved;
        // A crash while coming to rest is still a crash.
        if self.measurements.collision.is_none() {
            self.measurements.collision = collision;
        }
    }

    /// What the arm is near or touching, blocks included: why a move is stuck.
    pub fn contacts(&self) -> String {
        let list: Vec<String> = self
            .executor
            .world()
            .arm_collisions()
            .iter()
            .map(|c| {
                format!(
                    "{}–{} {:.0} mm",
                    c.link,
                    c.object_id,
                    1e3 * c.distance.max(0.0)
                )
            })
            .collect();
        if list.is_empty() {
            "nothing within 15 mm".into()
        } else {
            format!("near: {}", list.join(", "))
        }
    }

    /// Where the block is relative to the bin.
    pub fn placement(&self, scenario: &Scenario) -> Placement {
        placement(self.executor.world(), scenario)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Placement {
    /// Resting inside the bin's walls, not held.
    InBin,
    Held,
    /// Somewhere else: (x, y, z) of its centre.
    Elsewhere([f64; 3]),
}

pub fn placement(world: &SimWorld, scenario: &Scenario) -> Placement {
    if let GripperState::Closed { holding: Some(id) } = world.gripper_state() {
        if id == scenario.block {
            return Placement::Held;
        }
    }
    let Some(pose) = world.object_pose(&scenario.block) else {
        return Placement::Elsewhere([f64::NAN; 3]);
    };
    let p = pose.translation.vector;
    let bin = scenario.object(&scenario.bin);
    let wall = arm_cell::BIN_WALL_THICKNESS;
    let inside = (0..2).all(|k| (p[k] - bin.position[k]).abs() < 0.5 * bin.size[k] - wall)
        && p[2] < bin.top_z();
    if inside {
        Placement::InBin
    } else {
        Placement::Elsewhere([p[0], p[1], p[2]])
    }
}
