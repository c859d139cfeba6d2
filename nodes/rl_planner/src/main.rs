//! rl_planner: executes each SubgoalArray from /subgoals on the arm, sub-goal by
//! sub-goal, with the reach policy and the precision servo, publishing
//! /joint_velocity_cmd and /gripper_cmd at the control rate and /task_status throughout;
//! a CANCELLED status for its task (a cancel, the operator's /stop) brings the arm to rest.
//! The logic is in the library ([`ExecutionNode`]); this wires it to the topics.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use arm_cell::{AssetRoot, TaskState};
use arm_model::RobotModel;
use arm_planner_msgs::arm_planner_msgs as apm;
use arm_planner_msgs::convert::task_status;
use arm_planner_msgs::sensor_msgs;
use arm_planner_runtime::{header, qos, RosNode};
use rl_planner::execution::{ExecutorTick, SubgoalExecutor};
use rl_planner::node::{status_message, JointMap};
use rl_planner::{ActorCritic, ExecutionNode, RlPlannerParams};

fn main() -> Result<()> {
    let args = RosNode::args_from_env()?;
    let assets = AssetRoot::locate()?;
    let (mut node, params) =
        RosNode::with_parameters("rl_planner", args, &RlPlannerParams::defaults(&assets))?;
    // One observation at a time: libtorch's thread pool only adds latency (and spins
    // against the other nodes for the machine's cores).
    tch::set_num_threads(1);
    let model = RobotModel::from_urdf_file(&params.urdf_file)
        .with_context(|| format!("loading {}", params.urdf_file))?;
    let policy = ActorCritic::load_with_card(&model, &PathBuf::from(&params.reach_policy))?;
    let checker = params.plan_checker(&model).map_err(anyhow::Error::msg)?;
    let executor = SubgoalExecutor::new(params.execution_config(), policy, &model);
    // The preview runs the same policy on its own executor, so a running task is untouched.
    let preview_policy = ActorCritic::load_with_card(&model, &PathBuf::from(&params.reach_policy))?;
    let preview = params.motion_preview(&model, preview_policy)?;
    let mut exec = ExecutionNode::new(
        executor,
        checker,
        JointMap::of(&model),
        params.status_period,
    )
    .with_preview(preview);

    let plan_sub = node.subscription::<apm::SubgoalArray>("subgoals", qos::subgoals())?;
    let joint_sub =
        node.subscription::<sensor_msgs::JointState>("joint_states", qos::joint_states())?;
    let scene_sub = node.subscription::<apm::Scene>("scene", qos::scene())?;
    let others_status = node.subscription::<apm::TaskStatus>("task_status", qos::task_status())?;
    let cmd_pub = node.publisher::<apm::JointVelocity>("joint_velocity_cmd", qos::command())?;
    let grip_pub = node.publisher::<apm::GripperCommand>("gripper_cmd", qos::command())?;
    let status_pub = node.publisher::<apm::TaskStatus>("task_status", qos::task_status())?;
    node.spawn_background()?;

    let period = Duration::from_secs_f64(1.0 / params.control_rate);
    let shutdown = node.shutdown();
    let changes = node.parameter_changes();
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    tracing::info!(
        "executing sub-goals with {} at {:.0} Hz",
        params.reach_policy,
        params.control_rate
    );

    let publish = |exec: &mut ExecutionNode, tick: ExecutorTick| {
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
                name: exec.joints().arm.to_vec(),
                velocity: v.to_vec(),
            };
            if let Err(e) = cmd_pub.publish(msg) {
                tracing::warn!("/joint_velocity_cmd: {e:?}");
            }
        }
        let mut ended = false;
        for event in &tick.events {
            let msg = status_message(node.now(), event);
            ended |= msg.state >= apm::TaskStatus::SUCCEEDED;
            // A repeat says nothing new: at info it filled the logs (and /rosout's writer
            // history, which nobody may be reading) twice a second.
            match msg.state {
                apm::TaskStatus::FAILED => tracing::error!("task {}: {}", msg.task_id, msg.message),
                _ if tick.repeated => tracing::debug!("task {}: {}", msg.task_id, msg.message),
                _ => tracing::info!("task {}: {}", msg.task_id, msg.message),
            }
            if let Err(e) = status_pub.publish(msg) {
                tracing::warn!("/task_status: {e:?}");
            }
        }
        exec.published(&tick, clock());
        if ended {
            // The arm is at rest and the next task has not started.
            arm_planner_runtime::memory::release_free_memory();
        }
    };

    let read_joint_states = |exec: &mut ExecutionNode| {
        while let Ok(Some((msg, _))) = joint_sub.take() {
            exec.on_joint_state(&msg, clock());
        }
    };
    let mut next = Instant::now();
    while !shutdown.requested() {
        // Any accepted change: re-read the live-tunable parameters once.
        if changes.try_recv().is_ok() {
            while changes.try_recv().is_ok() {}
            exec.reconfigure(&node.parameters::<RlPlannerParams>()?);
        }
        read_joint_states(&mut exec);
        while let Ok(Some((scene, _))) = scene_sub.take() {
            exec.on_scene(&scene);
        }
        while let Ok(Some((st, _))) = others_status.take() {
            let tick = exec.on_task_status(&st, clock());
            publish(&mut exec, tick);
        }
        while let Ok(Some((msg, _))) = plan_sub.take() {
            match exec.on_plan(&msg, clock()) {
                Ok(Some(tick)) => publish(&mut exec, tick),
                Ok(None) => {}
                Err(refused) => {
                    tracing::error!("task {}: {}", refused.task_id, refused.reason);
                    let status = task_status(
                        header(&node, ""),
                        &refused.task_id,
                        TaskState::Failed,
                        refused.total_subgoals,
                        refused.reason,
                    );
                    if let Err(e) = status_pub.publish(status) {
                        tracing::warn!("/task_status: {e:?}");
                    }
                }
            }
        }
        // Again: a plan's motion preview above can take a few hundred ms, and the tick
        // would otherwise find the arm's state stale and stop the task it just started.
        read_joint_states(&mut exec);
        let tick = exec.tick(clock());
        publish(&mut exec, tick);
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
    let tick = exec.executor.cancel("rl_planner shutting down", clock());
    publish(&mut exec, tick);
    tracing::info!("rl_planner stopping");
    Ok(())
}
