//! rl_planner: executes each SubgoalArray from /subgoals on the arm, sub-goal by
//! sub-goal, with the reach policy and the precision servo, publishing
//! /joint_velocity_cmd and /gripper_cmd at the control rate and /task_status throughout.
//! All logic is in the library ([`SubgoalExecutor`]); this wires it to the topics.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use arm_planner_msgs::{arm_planner_msgs as apm, sensor_msgs};
use arm_planner_runtime::{header, qos, ParamSpec, RosNode};
use rl_planner::execution::{
    ExecutionConfig, ExecutorTick, JointFeedback, PlanChecker, StatusEvent, SubgoalExecutor,
    TakenTasks, TaskOutcome,
};
use rl_planner::{ActorCritic, WorkspaceRegion};
use sim_node::{default_urdf_path, ArmKinematics, RobotModel, ARM_DOF, BASE_LINK, TCP_LINK};

fn default_policy() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/policies/reach.safetensors")
}

fn specs() -> Vec<ParamSpec> {
    let e = ExecutionConfig::default();
    vec![
        ParamSpec::new(
            "urdf_file",
            default_urdf_path().display().to_string(),
            "URDF of the arm",
        )
        .read_only(),
        ParamSpec::new(
            "reach_policy",
            default_policy().display().to_string(),
            "Reach policy (safetensors, with its .json card)",
        )
        .read_only(),
        ParamSpec::new(
            "control_rate",
            60.0,
            "Rate of /joint_velocity_cmd while executing (Hz)",
        )
        .read_only()
        .range(1.0, 1000.0),
        ParamSpec::new(
            "precision_radius",
            e.precision_radius,
            "Distance to a target inside which the precision servo takes over (m)",
        )
        .range(0.0, 0.5),
        ParamSpec::new(
            "move_timeout",
            e.move_timeout,
            "Longest a move may take (s)",
        )
        .range(0.1, 600.0),
        ParamSpec::new(
            "feedback_timeout",
            e.feedback_timeout,
            "Joint states older than this stop the motion (s)",
        )
        .range(0.01, 10.0),
        ParamSpec::new(
            "gripper_timeout",
            e.gripper_timeout,
            "Longest a gripper step may take (s)",
        )
        .range(0.1, 60.0),
        ParamSpec::new(
            "status_period",
            0.5,
            "While a task runs, /task_status is repeated at least this often, so a supervisor \
             (task_planner) can tell a long move from a dead executor (s)",
        )
        .read_only()
        .range(0.05, 10.0),
        ParamSpec::new(
            "default_tolerance",
            0.01,
            "Success radius of a move_cart that gives none (m)",
        )
        .read_only()
        .range(0.001, 0.2),
        ParamSpec::new("max_subgoals", 64i64, "Longest plan accepted")
            .read_only()
            .range(1.0, 10000.0),
        ParamSpec::new(
            "workspace_min",
            vec![0.15, -0.5, 0.02],
            "Workspace box, lower corner (m); its z is the lowest TCP height",
        )
        .read_only(),
        ParamSpec::new(
            "workspace_max",
            vec![0.75, 0.5, 0.6],
            "Workspace box, upper corner (m)",
        )
        .read_only(),
    ]
}

fn xyz(v: Vec<f64>, name: &str) -> Result<[f64; 3]> {
    v.as_slice()
        .try_into()
        .map_err(|_| anyhow::anyhow!("{name} needs 3 values, got {}", v.len()))
}

/// Maps /joint_states (any order, maybe more joints) onto the model's arm and fingers.
struct JointMap {
    arm: [String; ARM_DOF],
    fingers: Vec<String>,
}

impl JointMap {
    fn feedback(&self, msg: &sensor_msgs::JointState, time: f64) -> Result<JointFeedback, String> {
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

fn status_message(node: &RosNode, event: &StatusEvent) -> apm::TaskStatus {
    match event {
        StatusEvent::Executing {
            task_id,
            index,
            total,
            message,
            path_length,
            elapsed,
        } => apm::TaskStatus {
            header: header(node, ""),
            task_id: task_id.clone(),
            state: apm::TaskStatus::EXECUTING,
            current_subgoal: *index as u32,
            total_subgoals: *total as u32,
            message: message.clone(),
            path_length: *path_length,
            elapsed: *elapsed,
        },
        StatusEvent::Finished {
            task_id,
            outcome,
            index,
            total,
            path_length,
            elapsed,
        } => {
            let (state, message) = match outcome {
                TaskOutcome::Succeeded => (
                    apm::TaskStatus::SUCCEEDED,
                    format!("done: {total} sub-goals, path {path_length:.3} m in {elapsed:.2} s"),
                ),
                TaskOutcome::Failed(r) => (apm::TaskStatus::FAILED, r.clone()),
                TaskOutcome::Cancelled(r) => (apm::TaskStatus::CANCELLED, r.clone()),
            };
            apm::TaskStatus {
                header: header(node, ""),
                task_id: task_id.clone(),
                state,
                current_subgoal: (*index).min(total.saturating_sub(1)) as u32,
                total_subgoals: *total as u32,
                message,
                path_length: *path_length,
                elapsed: *elapsed,
            }
        }
    }
}

fn main() -> Result<()> {
    let mut node = RosNode::from_env_args("rl_planner", specs())?;
    // One observation at a time: libtorch's thread pool only adds latency (and spins
    // against the other nodes for the machine's cores).
    tch::set_num_threads(1);
    let urdf: String = node.param("urdf_file")?;
    let model = RobotModel::from_urdf_file_with_chain(&urdf, BASE_LINK, TCP_LINK)
        .with_context(|| format!("loading {urdf}"))?;
    let policy_path: String = node.param("reach_policy")?;
    let policy = ActorCritic::load_with_card(&model, std::path::Path::new(&policy_path))?;
    let mut config = ExecutionConfig {
        precision_radius: node.param("precision_radius")?,
        move_timeout: node.param("move_timeout")?,
        feedback_timeout: node.param("feedback_timeout")?,
        gripper_timeout: node.param("gripper_timeout")?,
        ..ExecutionConfig::default()
    };
    let checker = PlanChecker {
        workspace: WorkspaceRegion {
            min: xyz(node.param("workspace_min")?, "workspace_min")?,
            max: xyz(node.param("workspace_max")?, "workspace_max")?,
        },
        default_tolerance: node.param("default_tolerance")?,
        max_subgoals: node.param::<i64>("max_subgoals")? as usize,
        kinematics: ArmKinematics::new(&model),
    };
    if let Some(p) = checker.workspace.problem() {
        anyhow::bail!("workspace_min/workspace_max: {p}");
    }
    let joints = JointMap {
        arm: std::array::from_fn(|i| model.arm_joint(i).name.clone()),
        fingers: model
            .gripper_joints()
            .iter()
            .map(|j| j.name.clone())
            .collect(),
    };
    let mut executor = SubgoalExecutor::new(config.clone(), policy, &model);
    let mut taken = TakenTasks::new(1024);

    let plan_sub = node.subscription::<apm::SubgoalArray>("subgoals", qos::subgoals())?;
    let joint_sub =
        node.subscription::<sensor_msgs::JointState>("joint_states", qos::joint_states())?;
    let scene_sub = node.subscription::<apm::Scene>("scene", qos::scene())?;
    // Someone else ending the running task (task_planner's supervision after a stall of this
    // loop, an operator) ends its motion too: a FAILED task must not keep the arm moving.
    let others_status = node.subscription::<apm::TaskStatus>("task_status", qos::task_status())?;
    let cmd_pub = node.publisher::<apm::JointVelocity>("joint_velocity_cmd", qos::command())?;
    let grip_pub = node.publisher::<apm::GripperCommand>("gripper_cmd", qos::command())?;
    let status_pub = node.publisher::<apm::TaskStatus>("task_status", qos::task_status())?;
    node.spawn_background()?;

    let period = Duration::from_secs_f64(1.0 / node.param::<f64>("control_rate")?);
    let shutdown = node.shutdown();
    let changes = node.parameter_changes();
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let mut bad_states = 0u64;
    let status_period: f64 = node.param("status_period")?;
    let last_status = std::cell::Cell::new(f64::NEG_INFINITY);
    tracing::info!(
        "executing sub-goals with {policy_path} at {:.0} Hz",
        1.0 / period.as_secs_f64()
    );

    let publish = |tick: ExecutorTick| {
        if let Some(close) = tick.gripper {
            let msg = apm::GripperCommand {
                header: header(&node, ""),
                close,
                max_effort: 0.0,
            };
            if let Err(e) = grip_pub.publish(msg) {
                tracing::warn!("/gripper_cmd: {e:?}");
            }
        }
        if let Some(v) = tick.velocity {
            let msg = apm::JointVelocity {
                header: header(&node, ""),
                name: joints.arm.to_vec(),
                velocity: v.to_vec(),
            };
            if let Err(e) = cmd_pub.publish(msg) {
                tracing::warn!("/joint_velocity_cmd: {e:?}");
            }
        }
        for event in &tick.events {
            let msg = status_message(&node, event);
            match msg.state {
                apm::TaskStatus::FAILED => tracing::error!("task {}: {}", msg.task_id, msg.message),
                _ => tracing::info!("task {}: {}", msg.task_id, msg.message),
            }
            if let Err(e) = status_pub.publish(msg) {
                tracing::warn!("/task_status: {e:?}");
            }
            last_status.set(clock());
        }
    };

    let mut next = Instant::now();
    while !shutdown.requested() {
        // Any accepted change: re-read the live-tunable parameters once.
        let mut changed = false;
        while changes.try_recv().is_ok() {
            changed = true;
        }
        if changed {
            config.precision_radius = node.param("precision_radius")?;
            config.move_timeout = node.param("move_timeout")?;
            config.feedback_timeout = node.param("feedback_timeout")?;
            config.gripper_timeout = node.param("gripper_timeout")?;
            executor.config = config.clone();
        }
        while let Ok(Some((msg, _))) = joint_sub.take() {
            match joints.feedback(&msg, clock()) {
                Ok(fb) => executor.on_feedback(fb),
                Err(e) => {
                    bad_states += 1;
                    if bad_states.is_power_of_two() {
                        tracing::warn!("/joint_states ignored ({bad_states} so far): {e}");
                    }
                }
            }
        }
        while let Ok(Some(_)) = scene_sub.take() {}
        while let Ok(Some((st, _))) = others_status.take() {
            // This node's own end of a task arrives after the task is over, so a terminal
            // status for the task still running is someone else's.
            let ended = matches!(
                st.state,
                apm::TaskStatus::FAILED | apm::TaskStatus::CANCELLED
            );
            if ended && executor.task_id() == Some(st.task_id.as_str()) {
                let reason = format!("ended elsewhere: {}", st.message);
                publish(executor.cancel(&reason, clock()));
            }
        }
        while let Ok(Some((msg, _))) = plan_sub.take() {
            if !taken.take(&msg.task_id) {
                tracing::debug!("task {}: a repeated copy of its plan, ignored", msg.task_id);
                continue;
            }
            match checker.check(&msg) {
                Ok(plan) => {
                    tracing::info!(
                        "task {}: {} sub-goals from {}",
                        plan.task_id,
                        plan.steps.len(),
                        msg.planner
                    );
                    let tick = executor.submit(plan, clock());
                    publish(tick);
                }
                Err(e) => {
                    // A refused plan changes nothing: a running task carries on.
                    let status = apm::TaskStatus {
                        header: header(&node, ""),
                        task_id: msg.task_id.clone(),
                        state: apm::TaskStatus::FAILED,
                        current_subgoal: 0,
                        total_subgoals: msg.subgoals.len() as u32,
                        message: format!("plan refused: {e}"),
                        path_length: 0.0,
                        elapsed: 0.0,
                    };
                    tracing::error!("task {}: plan refused: {e}", msg.task_id);
                    if let Err(e) = status_pub.publish(status) {
                        tracing::warn!("/task_status: {e:?}");
                    }
                }
            }
        }
        let mut tick = executor.tick(clock());
        if tick.events.is_empty() && clock() - last_status.get() >= status_period {
            tick.events.extend(executor.progress(clock()));
        }
        publish(tick);
        let late = Instant::now().saturating_duration_since(next);
        if late > period * 3 {
            tracing::warn!("control loop {:.0} ms late", late.as_secs_f64() * 1e3);
        }
        next += period;
        match next.checked_duration_since(Instant::now()) {
            Some(wait) => std::thread::sleep(wait),
            None => next = Instant::now(),
        }
    }
    publish(executor.cancel("rl_planner shutting down", clock()));
    tracing::info!("rl_planner stopping");
    Ok(())
}
