//! One interface over the two ways of simulating the arm, so the RL environment runs on
//! either: [`KinematicArmBackend`] (integrated clamped velocities, microseconds per step,
//! for training) and [`SimWorld`](crate::physics::SimWorld) (rapier physics with a scene,
//! for evaluation and execution).

use nalgebra::{Isometry3, Point3, Vector3};

use arm_cell::Scene;
use arm_model::{
    ArmKinematics, JointLimits, JointVector, KinematicArm, MotionError, RobotModel, StepOutcome,
    ARM_DOF,
};

/// What closing the gripper did. Closing never fails silently: an empty grasp says so.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GraspOutcome {
    /// A block was between the fingers and is now held.
    Grasped { object_id: String },
    /// The gripper was already holding this block; nothing changed.
    AlreadyHolding { object_id: String },
    /// No block was between the fingers: the gripper closed on nothing.
    Empty,
}

impl GraspOutcome {
    pub fn held_object(&self) -> Option<&str> {
        match self {
            GraspOutcome::Grasped { object_id } | GraspOutcome::AlreadyHolding { object_id } => {
                Some(object_id)
            }
            GraspOutcome::Empty => None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GripperState {
    Open,
    /// Closed, holding the named block or nothing.
    Closed {
        holding: Option<String>,
    },
}

impl GripperState {
    pub fn is_closed(&self) -> bool {
        matches!(self, GripperState::Closed { .. })
    }

    pub fn holding(&self) -> Option<&str> {
        match self {
            GripperState::Closed { holding } => holding.as_deref(),
            GripperState::Open => None,
        }
    }
}

/// The arm as the RL environment and the executor see it.
pub trait ArmBackend {
    fn joint_limits(&self) -> &[JointLimits; ARM_DOF];
    /// The arm at `q` at rest, the gripper open, the objects (if any) back at their scene
    /// poses. Positions outside the limits are an error.
    fn reset(&mut self, q: &JointVector) -> Result<(), MotionError>;
    /// Runs the commanded joint velocities (rad/s) for `dt` seconds. Commands are clamped to
    /// the velocity limits and stopped at the position limits; the outcome says where.
    fn advance(&mut self, cmd: &JointVector, dt: f64) -> StepOutcome;
    fn joint_positions(&self) -> JointVector;
    fn joint_velocities(&self) -> JointVector;
    fn tcp_pose(&self) -> Isometry3<f64>;
    fn tcp_position(&self) -> Point3<f64> {
        Point3::from(self.tcp_pose().translation.vector)
    }
    fn close_gripper(&mut self) -> GraspOutcome;
    /// Opens the gripper; returns the block it released, if it held one.
    fn open_gripper(&mut self) -> Option<String>;
    fn gripper_state(&self) -> GripperState;
    /// Simulated time since the last reset (s).
    fn time(&self) -> f64;
}

/// Half extents (m), in the TCP frame, of the box a block centre must lie in to be grasped
/// by either backend: between the finger pads (x across the pad width, y along the finger
/// travel, z along the tool axis).
pub const DEFAULT_GRASP_HALF_EXTENTS: [f64; 3] = [0.02, 0.025, 0.025];

/// The kinematic arm with its forward kinematics and a bookkeeping gripper: a close grasps
/// the nearest scene block whose centre is within the grasp box around the TCP, and the
/// held block's centre then follows the TCP. No gravity, no contacts.
#[derive(Clone, Debug)]
pub struct KinematicArmBackend {
    arm: KinematicArm,
    kinematics: ArmKinematics,
    /// Block ids and their scene centres (the reset state).
    scene_blocks: Vec<(String, Point3<f64>)>,
    blocks: Vec<Point3<f64>>,
    /// Index of the held block and its centre in the TCP frame.
    held: Option<(usize, Vector3<f64>)>,
    closed: bool,
    grasp_half_extents: Vector3<f64>,
    time: f64,
}

impl KinematicArmBackend {
    pub fn new(model: &RobotModel) -> Self {
        Self {
            arm: KinematicArm::from_model(model),
            kinematics: ArmKinematics::new(model),
            scene_blocks: Vec::new(),
            blocks: Vec::new(),
            held: None,
            closed: false,
            grasp_half_extents: Vector3::from(DEFAULT_GRASP_HALF_EXTENTS),
            time: 0.0,
        }
    }

    /// Tracks the scene's blocks so the gripper can tell a grasp from an empty close.
    pub fn with_scene(mut self, scene: &Scene) -> Self {
        self.scene_blocks = scene
            .blocks()
            .map(|b| (b.id.clone(), Point3::from(b.position)))
            .collect();
        self.blocks = self.scene_blocks.iter().map(|(_, p)| *p).collect();
        self
    }

    pub fn arm(&self) -> &KinematicArm {
        &self.arm
    }

    /// For setting the acceleration limits.
    pub fn arm_mut(&mut self) -> &mut KinematicArm {
        &mut self.arm
    }

    pub fn kinematics(&self) -> &ArmKinematics {
        &self.kinematics
    }

    /// Current centre of a tracked block.
    pub fn block_position(&self, id: &str) -> Option<Point3<f64>> {
        let i = self.scene_blocks.iter().position(|(b, _)| b == id)?;
        Some(match self.held {
            Some((h, offset)) if h == i => {
                self.kinematics.tcp_pose(self.arm.q()) * Point3::from(offset)
            }
            _ => self.blocks[i],
        })
    }
}

impl ArmBackend for KinematicArmBackend {
    fn joint_limits(&self) -> &[JointLimits; ARM_DOF] {
        self.kinematics.limits()
    }

    fn reset(&mut self, q: &JointVector) -> Result<(), MotionError> {
        self.arm.reset(q)?;
        self.blocks.clear();
        self.blocks
            .extend(self.scene_blocks.iter().map(|(_, p)| *p));
        self.held = None;
        self.closed = false;
        self.time = 0.0;
        Ok(())
    }

    fn advance(&mut self, cmd: &JointVector, dt: f64) -> StepOutcome {
        let outcome = self.arm.step(cmd, dt);
        if dt.is_finite() && dt > 0.0 {
            self.time += dt;
        }
        outcome
    }

    fn joint_positions(&self) -> JointVector {
        *self.arm.q()
    }

    fn joint_velocities(&self) -> JointVector {
        *self.arm.qdot()
    }

    fn tcp_pose(&self) -> Isometry3<f64> {
        self.kinematics.tcp_pose(self.arm.q())
    }

    fn close_gripper(&mut self) -> GraspOutcome {
        if let Some((i, _)) = self.held {
            return GraspOutcome::AlreadyHolding {
                object_id: self.scene_blocks[i].0.clone(),
            };
        }
        self.closed = true;
        let tcp = self.tcp_pose();
        let nearest = self
            .blocks
            .iter()
            .enumerate()
            .map(|(i, p)| (i, tcp.inverse_transform_point(p).coords))
            .filter(|(_, local)| (0..3).all(|k| local[k].abs() <= self.grasp_half_extents[k]))
            .min_by(|a, b| a.1.norm().total_cmp(&b.1.norm()));
        match nearest {
            Some((i, local)) => {
                self.held = Some((i, local));
                GraspOutcome::Grasped {
                    object_id: self.scene_blocks[i].0.clone(),
                }
            }
            None => GraspOutcome::Empty,
        }
    }

    fn open_gripper(&mut self) -> Option<String> {
        self.closed = false;
        let (i, offset) = self.held.take()?;
        // Without gravity the block stays where it was let go.
        self.blocks[i] = self.tcp_pose() * Point3::from(offset);
        Some(self.scene_blocks[i].0.clone())
    }

    fn gripper_state(&self) -> GripperState {
        if self.closed {
            GripperState::Closed {
                holding: self.held.map(|(i, _)| self.scene_blocks[i].0.clone()),
            }
        } else {
            GripperState::Open
        }
    }

    fn time(&self) -> f64 {
        self.time
    }
}

/// A backend whose velocity commands change by at most `limit · dt` per step — what the
/// kinematic training model does, and what rapier's velocity motors (and sim_node) do not.
/// Evaluating a policy in physics through this isolates the physics gap from the
/// acceleration gap.
pub struct AccelerationLimited<B> {
    pub inner: B,
    limit: f64,
    last: JointVector,
}

impl<B: ArmBackend> AccelerationLimited<B> {
    pub fn new(inner: B, limit: f64) -> Self {
        let last = inner.joint_velocities();
        Self { inner, limit, last }
    }
}

impl<B: ArmBackend> ArmBackend for AccelerationLimited<B> {
    fn joint_limits(&self) -> &[JointLimits; ARM_DOF] {
        self.inner.joint_limits()
    }

    fn reset(&mut self, q: &JointVector) -> Result<(), MotionError> {
        self.inner.reset(q)?;
        self.last = [0.0; ARM_DOF];
        Ok(())
    }

    fn advance(&mut self, cmd: &JointVector, dt: f64) -> StepOutcome {
        let step = self.limit * dt.max(0.0);
        let limited: JointVector =
            std::array::from_fn(|i| self.last[i] + (cmd[i] - self.last[i]).clamp(-step, step));
        self.last = limited;
        self.inner.advance(&limited, dt)
    }

    fn joint_positions(&self) -> JointVector {
        self.inner.joint_positions()
    }

    fn joint_velocities(&self) -> JointVector {
        self.inner.joint_velocities()
    }

    fn tcp_pose(&self) -> Isometry3<f64> {
        self.inner.tcp_pose()
    }

    fn close_gripper(&mut self) -> GraspOutcome {
        self.inner.close_gripper()
    }

    fn open_gripper(&mut self) -> Option<String> {
        self.inner.open_gripper()
    }

    fn gripper_state(&self) -> GripperState {
        self.inner.gripper_state()
    }

    fn time(&self) -> f64 {
        self.inner.time()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arm_cell::{AssetRoot, HOME};

    #[test]
    fn commands_ramp_at_the_acceleration_limit() {
        let model = RobotModel::from_urdf_file(AssetRoot::locate().unwrap().urdf()).unwrap();
        let mut arm = KinematicArmBackend::new(&model);
        // A training model that itself would allow 1000 rad/s²: only the wrapper limits.
        arm.arm_mut()
            .set_acceleration_limits([1000.0; ARM_DOF])
            .unwrap();
        arm.reset(&HOME).unwrap();
        let mut limited = AccelerationLimited::new(arm, 10.0);
        let dt = 1.0 / 60.0;
        let cmd = [1.0, -1.0, 0.5, 0.0, 0.0, 0.0];
        limited.advance(&cmd, dt);
        let v = limited.joint_velocities();
        assert!((v[0] - 10.0 * dt).abs() < 1e-9, "{v:?}");
        assert!((v[1] + 10.0 * dt).abs() < 1e-9, "{v:?}");
        for _ in 0..10 {
            limited.advance(&cmd, dt);
        }
        let v = limited.joint_velocities();
        assert!(
            (v[0] - 1.0).abs() < 1e-9 && (v[2] - 0.5).abs() < 1e-9,
            "{v:?}"
        );
        limited.reset(&HOME).unwrap();
        limited.advance(&cmd, dt);
        assert!((limited.joint_velocities()[0] - 10.0 * dt).abs() < 1e-9);
    }
}
