//! The whole-task policy closed loop in rapier physics: the entry point the experiment
//! harness calls, and what `evaluate` measures the shipped policy with.

use arm_cell::{collision_objects, ObjectKind, Scene, SceneObject};
use arm_model::collision::{ArmBody, AttachedObject, CollisionChecker};
use arm_model::JointVector;
use nalgebra::{Point3, Vector3};
use serde::Serialize;
use sim_node::{ArmBackend, SimWorld};

use rl_planner::policy::{
    joint_velocities, ActorCritic, PolicyError, PICK_PLACE_ACTION_SIZE, PICK_PLACE_OBSERVATION_SIZE,
};

use super::observation::{nearest_obstacles, observation, TaskState};
use super::task::PickPlaceTaskConfig;

#[derive(Debug, thiserror::Error)]
pub enum PickPlaceError {
    #[error("the scene has no object `{0}`")]
    MissingObject(String),
    #[error("scene object `{id}` is a {kind}, not a {want}")]
    WrongKind {
        id: String,
        kind: ObjectKind,
        want: ObjectKind,
    },
    #[error("timeout {0} s must be finite and positive")]
    Timeout(f64),
    #[error("the policy takes {observation} observations and gives {action} actions; a whole-task policy takes {PICK_PLACE_OBSERVATION_SIZE} and gives {PICK_PLACE_ACTION_SIZE}")]
    NotWholeTask { observation: i64, action: i64 },
    #[error("task config: {0}")]
    Config(String),
    #[error(transparent)]
    Policy(#[from] PolicyError),
}

/// One closed-loop pick-and-place in physics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PickPlaceEpisode {
    /// The block came to rest inside the bin, with no arm collision on the way.
    pub success: bool,
    /// Tool-centre path (m).
    pub path_length: f64,
    /// Simulated seconds, from the start to the block at rest after the release (or to
    /// the failure or the timeout).
    pub elapsed: f64,
    /// An arm or gripper link touched the table, a bin or an obstacle.
    pub collided: bool,
    /// The gripper let the block go and it did not end up in the bin.
    pub dropped: bool,
    pub reason: String,
}

/// After a release, physics runs on (arm still) until the block rests, at most this long (s).
const SETTLE_LIMIT: f64 = 2.0;
/// The block rests when it moves less than this per control step (m) ...
const REST_MOTION: f64 = 2e-4;
/// ... for this many control steps in a row.
const REST_STEPS: usize = 6;

/// Runs the whole-task policy closed loop at the control rate on a SimWorld that already
/// holds the scene; `block` and `bin` are scene object ids; `body` is the arm's collision
/// model, which tells the policy where the obstacles are (everything on the table but the
/// block); stops at success, failure or `timeout` seconds of simulated time. The task
/// config is the shipped policy's (the defaults of [`PickPlaceTaskConfig`]).
pub fn run_pick_place(
    world: &mut SimWorld,
    policy: &ActorCritic,
    body: &ArmBody,
    block: &str,
    bin: &str,
    timeout: f64,
) -> Result<PickPlaceEpisode, PickPlaceError> {
    run_pick_place_with(
        world,
        policy,
        body,
        block,
        bin,
        timeout,
        &PickPlaceTaskConfig::default(),
    )
}

fn object_of_kind(
    world: &SimWorld,
    id: &str,
    want: ObjectKind,
) -> Result<SceneObject, PickPlaceError> {
    let spec = world
        .object_specs()
        .find(|o| o.id == id)
        .ok_or_else(|| PickPlaceError::MissingObject(id.into()))?;
    if spec.kind != want {
        return Err(PickPlaceError::WrongKind {
            id: id.into(),
            kind: spec.kind,
            want,
        });
    }
    Ok(spec.clone())
}

/// The task's state read from physics, as the policy sees it: the block and the bin, and
/// the arm's body against everything else on the table (the table itself aside), the
/// block attached while the fingers hold it.
pub struct PhysicsObserver {
    checker: CollisionChecker,
    block: SceneObject,
    bin_centre: Point3<f64>,
}

impl PhysicsObserver {
    /// The obstacles are taken where they stand now (a nudged block stays where it was
    /// seen); `block` is the block to move and `bin` the id of the bin it goes to (both
    /// in the world: [`run_pick_place_with`] checks them; panics on a missing bin).
    pub fn new(world: &SimWorld, body: &ArmBody, block: &SceneObject, bin: &str) -> Self {
        let poses = world.object_poses();
        let obstacles = Scene {
            objects: world
                .object_specs()
                .filter(|o| o.kind != ObjectKind::Table && o.id != block.id)
                .map(|o| {
                    let mut o = o.clone();
                    let pose = poses[&o.id];
                    o.position = pose.translation.vector.into();
                    o.yaw = pose.rotation.euler_angles().2;
                    o
                })
                .collect(),
        };
        let mut checker = CollisionChecker::new(body.clone());
        checker.set_objects(&collision_objects(&obstacles));
        let bin_centre = Point3::from(poses[bin].translation.vector);
        PhysicsObserver {
            checker,
            block: block.clone(),
            bin_centre,
        }
    }

    /// The state now; attaches the block to the arm's body when the fingers have taken it.
    pub fn state(&mut self, world: &SimWorld) -> TaskState {
        let id = self.block.id.as_str();
        let gripper = world.gripper_state();
        let holding = gripper.holding() == Some(id);
        let (q, tcp) = (world.joint_positions(), world.tcp_pose());
        let block = world.object_pose(id).expect("the block exists");
        if holding != self.checker.held().is_some() {
            let held = holding.then(|| AttachedObject {
                name: id.into(),
                tcp_to_object: tcp.inverse() * block,
                half_extents: Vector3::from(self.block.size) * 0.5,
            });
            self.checker.set_held(held.as_ref());
        }
        let finger = world.finger_positions().first().copied().unwrap_or(0.0);
        TaskState {
            q,
            qdot: world.joint_velocities(),
            tcp,
            block: Point3::from(block.translation.vector),
            bin: self.bin_centre,
            closed: gripper.is_closed(),
            holding,
            nearest: nearest_obstacles(&self.checker, &q, finger),
        }
    }
}

/// [`run_pick_place`] with the task config the policy was trained with.
pub fn run_pick_place_with(
    world: &mut SimWorld,
    policy: &ActorCritic,
    body: &ArmBody,
    block: &str,
    bin: &str,
    timeout: f64,
    config: &PickPlaceTaskConfig,
) -> Result<PickPlaceEpisode, PickPlaceError> {
    if !(timeout.is_finite() && timeout > 0.0) {
        return Err(PickPlaceError::Timeout(timeout));
    }
    if let Some(p) = config.problem() {
        return Err(PickPlaceError::Config(p));
    }
    if policy.spec.observation != PICK_PLACE_OBSERVATION_SIZE as i64
        || policy.spec.action != PICK_PLACE_ACTION_SIZE as i64
    {
        return Err(PickPlaceError::NotWholeTask {
            observation: policy.spec.observation,
            action: policy.spec.action,
        });
    }
    let block_spec = object_of_kind(world, block, ObjectKind::Block)?;
    let bin_spec = object_of_kind(world, bin, ObjectKind::Bin)?;
    let block_position = |w: &SimWorld| {
        Point3::from(
            w.object_pose(block)
                .expect("the block exists")
                .translation
                .vector,
        )
    };
    let mut observer = PhysicsObserver::new(world, body, &block_spec, bin);
    let velocity_limits = world.joint_limits().map(|l| l.velocity);
    let dt = config.dt();
    let t0 = world.time();
    let mut path = 0.0;
    let mut tcp_before = world.tcp_position();
    let mut released = false;
    let mut reason = String::new();
    // The policy was trained on an arm whose joints accelerate at most at the task's
    // limit; rapier's velocity motors follow a command at once. Commands pass through the
    // same acceleration limit (as the real arm's bridge limits acceleration), so the
    // physics arm moves as the policy learned it would.
    let mut sent = world.joint_velocities();
    let mut collided = false;
    loop {
        if world.time() - t0 >= timeout - 1e-9 {
            reason = format!("timeout after {timeout} s");
            break;
        }
        let state = observer.state(world);
        let action = policy.act(&observation(config, &state))?;
        let g = action[PICK_PLACE_ACTION_SIZE - 1] as f64;
        if g > config.close_threshold && !state.closed {
            let outcome = world.close_gripper();
            tracing::debug!(t = world.time() - t0, ?outcome, "gripper closed");
        } else if g < config.open_threshold && state.closed {
            let let_go = world.open_gripper();
            tracing::debug!(t = world.time() - t0, ?let_go, "gripper opened");
            if let_go.as_deref() == Some(block) {
                released = true;
                break;
            }
        }
        let wanted = joint_velocities(&action, &velocity_limits, config.action_scale);
        let dv = config.acceleration_limit * dt;
        let cmd: JointVector =
            std::array::from_fn(|i| sent[i] + (wanted[i] - sent[i]).clamp(-dv, dv));
        sent = cmd;
        world.advance(&cmd, dt);
        let tcp = world.tcp_position();
        path += (tcp - tcp_before).norm();
        tcp_before = tcp;
        if let Some(c) = world
            .arm_collisions()
            .into_iter()
            .find(|c| c.kind != ObjectKind::Block)
        {
            collided = true;
            reason = format!("{} touched {} ({})", c.link, c.object_id, c.kind);
            break;
        }
    }
    if released {
        // The arm holds still while the block falls and settles.
        let (mut still, settle_start) = (0, world.time());
        let mut last = block_position(world);
        while still < REST_STEPS && world.time() - settle_start < SETTLE_LIMIT {
            world.advance(&[0.0; 6], dt);
            let now = block_position(world);
            still = if (now - last).norm() < REST_MOTION {
                still + 1
            } else {
                0
            };
            last = now;
        }
    }
    let p = block_position(world);
    // Inside the walls, below the rim, and down in the bin (a quarter block over its floor).
    let in_bin = bin_spec.bin_holds([p.x, p.y, p.z], 0.25 * block_spec.size[2]);
    let success = released && in_bin && !collided;
    let dropped = released && !in_bin;
    if reason.is_empty() {
        reason = if success {
            "block at rest in the bin".into()
        } else {
            let p = block_position(world);
            format!(
                "released, but the block rests at ({:.3}, {:.3}, {:.3}), outside the bin",
                p.x, p.y, p.z
            )
        };
    }
    Ok(PickPlaceEpisode {
        success,
        path_length: path,
        elapsed: world.time() - t0,
        collided,
        dropped,
        reason,
    })
}
