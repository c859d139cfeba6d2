//! rl_planner's node without DDS: its parameters, and what it does with each message —
//! a plan checked and started (each task id once), joint states mapped onto the arm, a task
//! ended elsewhere ended here too, the status repeated while a task runs — with the
//! messages to publish coming out of [`ExecutionNode`]. Time is passed in.

use arm_cell::{AssetRoot, Scene, TaskState, Workspace};
use arm_model::collision::{ArmBody, BodyError, ClearanceMargins};
use arm_model::{ArmKinematics, KinematicArm, RobotModel, ARM_DOF};
use arm_planner_msgs::arm_planner_msgs as apm;
use arm_planner_msgs::convert::{self, header, task_status};
use arm_planner_msgs::{builtin_interfaces, geometry_msgs, sensor_msgs};
use nalgebra::Point3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::ActorCritic;

use crate::execution::{
    ExecutionConfig, ExecutorTick, JointFeedback, MotionPreview, PlanChecker, StatusEvent,
    SubgoalExecutor, TakenTasks, TaskOutcome,
};

/// Executes each plan from /subgoals on the arm, sub-goal by sub-goal: the PPO reach
/// policy in free space, a precision servo for the last centimetres, gripper steps
/// confirmed from the finger joints; /joint_velocity_cmd and /gripper_cmd at the control
/// rate, /task_status throughout. Parameters: params/rl_planner.yaml; a move's limits
/// change live.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
pub struct RlPlannerParams {
    /// URDF of the arm (default: the assets' GBT-C5A).
    pub urdf_file: String,
    /// Reach policy (safetensors, with its .json card; default: the shipped one).
    pub reach_policy: String,
    /// Rate of /joint_velocity_cmd while executing (Hz).
    #[schemars(range(min = 1.0, max = 1000.0))]
    pub control_rate: f64,
    /// Distance to a target inside which the precision servo takes over (m).
    #[schemars(range(min = 0.0, max = 0.5), extend("readOnly" = false))]
    pub precision_radius: f64,
    /// Longest a move may take (s).
    #[schemars(range(min = 0.1, max = 600.0), extend("readOnly" = false))]
    pub move_timeout: f64,
    /// Joint states older than this stop the motion (s).
    #[schemars(range(min = 0.01, max = 10.0), extend("readOnly" = false))]
    pub feedback_timeout: f64,
    /// Longest a gripper step may take (s).
    #[schemars(range(min = 0.1, max = 60.0), extend("readOnly" = false))]
    pub gripper_timeout: f64,
    /// While a task runs, /task_status is repeated at least this often, so a supervisor
    /// (task_planner) can tell a long move from a dead executor (s).
    #[schemars(range(min = 0.05, max = 10.0))]
    pub status_period: f64,
    /// Success radius of a move_cart that gives none (m).
    #[schemars(range(min = 0.001, max = 0.2))]
    pub default_tolerance: f64,
    /// Longest plan accepted.
    #[schemars(range(min = 1, max = 10000))]
    pub max_subgoals: u32,
    /// The box every move_cart target must lie in.
    pub workspace: Workspace,
    /// Clearance every arm link must keep from the scene's objects over the motion a plan
    /// implies, previewed when it arrives; a plan that would come closer is refused before
    /// the arm moves (m; 0 previews for contacts only).
    #[schemars(range(min = 0.0, max = 0.1), extend("readOnly" = false))]
    pub clearance_margin: f64,
    /// The same for what rides on the flange (the gripper, the fingers, the held block),
    /// which works close to blocks, bin walls and the table (m).
    #[schemars(range(min = 0.0, max = 0.05), extend("readOnly" = false))]
    pub tool_clearance_margin: f64,
    /// The largest lean from straight down a grasp may take to keep the arm clear of what
    /// stands next to the block (rad; about the fingers' axis, so the pads still meet the
    /// block's faces; 0 keeps every grasp vertical).
    #[schemars(range(min = 0.0, max = 0.6), extend("readOnly" = false))]
    pub max_grasp_tilt: f64,
}

impl RlPlannerParams {
    pub fn defaults(assets: &AssetRoot) -> Self {
        let e = ExecutionConfig::default();
        RlPlannerParams {
            urdf_file: assets.urdf().display().to_string(),
            reach_policy: assets.policy("reach").display().to_string(),
            control_rate: 60.0,
            precision_radius: e.precision_radius,
            move_timeout: e.move_timeout,
            feedback_timeout: e.feedback_timeout,
            gripper_timeout: e.gripper_timeout,
            status_period: 0.5,
            default_tolerance: 0.01,
            max_subgoals: 64,
            workspace: Workspace::CELL,
            clearance_margin: 0.01,
            tool_clearance_margin: 0.003,
            max_grasp_tilt: crate::execution::grasp::DEFAULT_MAX_TILT,
        }
    }

    pub fn clearance_margins(&self) -> ClearanceMargins {
        ClearanceMargins {
            arm: self.clearance_margin,
            tool: self.tool_clearance_margin,
        }
    }

    /// The executor's configuration with these parameters' live-tunable values.
    pub fn execution_config(&self) -> ExecutionConfig {
        ExecutionConfig {
            precision_radius: self.precision_radius,
            move_timeout: self.move_timeout,
            feedback_timeout: self.feedback_timeout,
            gripper_timeout: self.gripper_timeout,
            ..ExecutionConfig::default()
        }
    }

    /// The preview a plan's motion goes through on arrival (its own executor running
    /// `policy`, a second copy of the live one, with these parameters).
    pub fn motion_preview(
        &self,
        model: &RobotModel,
        policy: ActorCritic,
    ) -> Result<MotionPreview, BodyError> {
        let mut preview = MotionPreview::new(
            SubgoalExecutor::new(self.execution_config(), policy, model),
            ArmBody::new(model)?,
            KinematicArm::from_model(model),
            self.clearance_margins(),
            1.0 / self.control_rate,
        );
        preview.grasps.max_tilt = self.max_grasp_tilt;
        preview.ceiling = self.workspace.max[2];
        Ok(preview)
    }

    /// What every plan is checked against on arrival.
    pub fn plan_checker(&self, model: &RobotModel) -> Result<PlanChecker, String> {
        if let Some(p) = self.workspace.problem() {
            return Err(format!("workspace: {p}"));
        }
        Ok(PlanChecker {
            workspace: self.workspace,
            default_tolerance: self.default_tolerance,
            max_subgoals: self.max_subgoals as usize,
            kinematics: ArmKinematics::new(model),
        })
    }
}

/// Maps /joint_states (any order, maybe more joints) onto the model's arm and fingers.
#[derive(Clone, Debug)]
pub struct JointMap {
    pub arm: [String; ARM_DOF],
    pub fingers: Vec<String>,
}

impl JointMap {
    pub fn of(model: &RobotModel) -> Self {
        JointMap {
            arm: std::array::from_fn(|i| model.arm_joint(i).name.clone()),
            fingers: model
                .gripper_joints()
                .iter()
                .map(|j| j.name.clone())
                .collect(),
        }
    }

    pub fn feedback(
        &self,
        msg: &sensor_msgs::JointState,
        time: f64,
    ) -> Result<JointFeedback, String> {
        let find = |name: &str| msg.name.iter().position(|n| n == name);
        let mut q = [0.0; ARM_DOF];
        let mut qdot = [0.0; ARM_DOF];
        for (i, name) in self.arm.iter().enumerate() {
            let k = find(name).ok_or_else(|| format!("joint {name} missing from /joint_states"))?;
            q[i] = *msg
                .position
                .get(k)
                .ok_or_else(|| format!("no position for {name}"))?;
            qdot[i] = msg.velocity.get(k).copied().unwrap_or(0.0);
            if !(q[i].is_finite() && qdot[i].is_finite()) {
                return Err(format!("joint {name} state is not finite"));
            }
        }
        let fingers = self
            .fingers
            .iter()
            .filter_map(|n| find(n).and_then(|k| msg.position.get(k).copied()))
            .filter(|v| v.is_finite())
            .collect();
        Ok(JointFeedback {
            q,
            qdot,
            fingers,
            time,
        })
    }
}

/// The /task_status message of an executor event.
pub fn status_message(stamp: builtin_interfaces::Time, event: &StatusEvent) -> apm::TaskStatus {
    match event {
        StatusEvent::Executing {
            task_id,
            index,
            total,
            message,
            path_length,
            elapsed,
            tool,
        } => apm::TaskStatus {
            current_subgoal: *index as u32,
            path_length: *path_length,
            elapsed: *elapsed,
            tool_position: tool_position(tool),
            ..task_status(
                header(stamp, ""),
                task_id,
                TaskState::Executing,
                *total as u32,
                message.clone(),
            )
        },
        StatusEvent::Finished {
            task_id,
            outcome,
            index,
            total,
            path_length,
            elapsed,
            tool,
        } => {
            let (state, message) = match outcome {
                TaskOutcome::Succeeded => (
                    TaskState::Succeeded,
                    format!("done: {total} sub-goals, path {path_length:.3} m in {elapsed:.2} s"),
                ),
                TaskOutcome::Failed(r) => (TaskState::Failed, r.clone()),
                TaskOutcome::Cancelled(r) => (TaskState::Cancelled, r.clone()),
            };
            apm::TaskStatus {
                current_subgoal: (*index).min(total.saturating_sub(1)) as u32,
                path_length: *path_length,
                elapsed: *elapsed,
                tool_position: tool_position(tool),
                ..task_status(header(stamp, ""), task_id, state, *total as u32, message)
            }
        }
    }
}

fn tool_position(tool: &Option<Point3<f64>>) -> geometry_msgs::Point {
    tool.as_ref().map(convert::point_msg).unwrap_or_default()
}

/// A plan refused on arrival: FAILED, and a running task carries on.
#[derive(Clone, Debug, PartialEq)]
pub struct RefusedPlan {
    pub task_id: String,
    pub total_subgoals: u32,
    pub reason: String,
}

/// The executor with what the node adds around it.
pub struct ExecutionNode {
    pub executor: SubgoalExecutor,
    checker: PlanChecker,
    joints: JointMap,
    taken: TakenTasks,
    status_period: f64,
    last_status: f64,
    bad_states: u64,
    /// The plan's motion previewed against the scene before it starts (None: not checked).
    preview: Option<MotionPreview>,
    scene: Option<Scene>,
    feedback: Option<JointFeedback>,
}

impl ExecutionNode {
    pub fn new(
        executor: SubgoalExecutor,
        checker: PlanChecker,
        joints: JointMap,
        status_period: f64,
    ) -> Self {
        ExecutionNode {
            executor,
            checker,
            joints,
            taken: TakenTasks::new(1024),
            status_period,
            last_status: f64::NEG_INFINITY,
            bad_states: 0,
            preview: None,
            scene: None,
            feedback: None,
        }
    }

    /// Previews every accepted plan's motion against the latest /scene before it starts.
    pub fn with_preview(mut self, preview: MotionPreview) -> Self {
        self.preview = Some(preview);
        self
    }

    /// The latest /scene.
    pub fn on_scene(&mut self, msg: &apm::Scene) {
        self.scene = Some(convert::scene(msg));
    }

    pub fn joints(&self) -> &JointMap {
        &self.joints
    }

    /// Live-tunable parameters changed.
    pub fn reconfigure(&mut self, params: &RlPlannerParams) {
        self.executor.config = params.execution_config();
        if let Some(preview) = &mut self.preview {
            preview.margins = params.clearance_margins();
            preview.grasps.max_tilt = params.max_grasp_tilt;
        }
    }

    /// A /joint_states sample at `now`; malformed ones are counted and logged sparsely.
    pub fn on_joint_state(&mut self, msg: &sensor_msgs::JointState, now: f64) {
        match self.joints.feedback(msg, now) {
            Ok(fb) => {
                self.feedback = Some(fb.clone());
                self.executor.on_feedback(fb);
            }
            Err(e) => {
                self.bad_states += 1;
                if self.bad_states.is_power_of_two() {
                    tracing::warn!("/joint_states ignored ({} so far): {e}", self.bad_states);
                }
            }
        }
    }

    /// A /task_status from anyone: someone else ending the running task (task_planner's
    /// supervision after a stall of this loop, a cancel, an operator's stop) ends its
    /// motion too. This node's own end of a task arrives after the task is over, so a
    /// terminal status for the task still running is someone else's.
    pub fn on_task_status(&mut self, msg: &apm::TaskStatus, now: f64) -> ExecutorTick {
        let ended = matches!(
            convert::task_state(msg.state),
            Some(TaskState::Failed | TaskState::Cancelled)
        );
        if !ended {
            return ExecutorTick::default();
        }
        if self.executor.task_id() == Some(msg.task_id.as_str()) {
            let reason = format!("ended elsewhere: {}", msg.message);
            return self.executor.cancel(&reason, now);
        }
        // Ended before its plan got here (a cancel racing the hand-over): the plan, when
        // it arrives, must not start.
        self.taken.take(&msg.task_id);
        ExecutorTick::default()
    }

    /// A plan from /subgoals: a copy of one already taken is ignored, a bad one refused
    /// (nothing changes), a good one starts (pre-empting the running one).
    pub fn on_plan(
        &mut self,
        msg: &apm::SubgoalArray,
        now: f64,
    ) -> Result<Option<ExecutorTick>, RefusedPlan> {
        if !self.taken.take(&msg.task_id) {
            tracing::debug!("task {}: a repeated copy of its plan, ignored", msg.task_id);
            return Ok(None);
        }
        let refused = |reason: String| RefusedPlan {
            task_id: msg.task_id.clone(),
            total_subgoals: msg.subgoals.len() as u32,
            reason,
        };
        match self.checker.check(msg) {
            Ok(mut plan) => {
                if let (Some(preview), Some(scene), Some(start)) =
                    (&mut self.preview, &self.scene, &self.feedback)
                {
                    match preview.prepare(&plan, scene, start) {
                        Ok((prepared, seen)) => {
                            tracing::debug!(
                                "task {}: motion previewed ({:.1} s), closest {:?}",
                                plan.task_id,
                                seen.duration,
                                seen.closest
                            );
                            plan = prepared;
                        }
                        Err(contact) => return Err(refused(format!("plan refused: {contact}"))),
                    }
                }
                tracing::info!(
                    "task {}: {} sub-goals from {}",
                    plan.task_id,
                    plan.steps.len(),
                    msg.planner
                );
                Ok(Some(self.executor.submit(plan, now)))
            }
            Err(e) => Err(refused(format!("plan refused: {e}"))),
        }
    }

    /// One control period at `now`: the executor's tick, with the running task's progress
    /// repeated when nothing was said for a status period.
    pub fn tick(&mut self, now: f64) -> ExecutorTick {
        let mut tick = self.executor.tick(now);
        if tick.events.is_empty() && now - self.last_status >= self.status_period {
            tick.events.extend(self.executor.progress(now));
            tick.repeated = !tick.events.is_empty();
        }
        tick
    }

    /// The node published `tick`'s events at `now`.
    pub fn published(&mut self, tick: &ExecutorTick, now: f64) {
        if !tick.events.is_empty() {
            self.last_status = now;
        }
    }
}
