//! task_planner: /instruction (std_msgs/String) or a goal of the /execute_instruction
//! action → a validated plan on /subgoals, with /task_status PLANNING, then FAILED (with the
//! reasons, nothing published) or handed to execution; the /stop service and topic cancel
//! every task; with approval required the plan waits on /plan_review for /approve_plan.
//! Planning (the LLM's HTTP round trips included) runs on a worker thread, outside any
//! async runtime, so the node keeps answering meanwhile. The task's life cycle and the
//! action's goals are the library's ([`TaskLifecycle`], [`GoalBook`]); this wires them to
//! the topics, services, the action and the worker.
//!
//! The planner is chosen by the `planner` parameter (auto, offline, llm); see
//! `task_planner::backend` for the rules and for `llm.fallback_offline`.

use std::collections::BTreeMap;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::Result;
use arm_cell::{Scene, TaskState};
use arm_planner_msgs::convert::{self, subgoal_array, task_status};
use arm_planner_msgs::{arm_planner_msgs as apm, std_msgs, std_srvs};
use arm_planner_runtime::action::{goal_bytes, goal_id};
use arm_planner_runtime::ros2_client::action::{
    CancelGoalResponse, GetResultResponse, GoalInfo, SendGoalResponse,
};
use arm_planner_runtime::ros2_client::action_msgs::CancelGoalResponseEnum;
use arm_planner_runtime::ros2_client::builtin_interfaces::Time as DdsTime;
use arm_planner_runtime::ros2_client::RmwRequestId;
use arm_planner_runtime::{header, qos, ActionServerOf, RosNode, ServiceServer, Wire};
use task_planner::goals::GoalUuid;
use task_planner::{
    goal_messages, GoalBook, GoalOptions, Output, Plan, TaskLifecycle, TaskPlannerParams,
};

type ExecuteInstruction = ActionServerOf<
    apm::ExecuteInstructionGoal,
    apm::ExecuteInstructionResult,
    apm::ExecuteInstructionFeedback,
>;
type Goals = GoalBook<RmwRequestId, apm::ExecuteInstructionResult>;
/// Finished goals are kept this long (and at most this many) for a late result request.
const KEEP_FINISHED_GOALS: Duration = Duration::from_secs(300);
const MAX_FINISHED_GOALS: usize = 64;

struct Job {
    task_id: String,
    instruction: String,
}

enum Planned {
    Plan {
        task_id: String,
        instruction: String,
        plan: Plan,
        planner: &'static str,
        by: String,
    },
    /// The goal holds already: nothing to execute.
    Done {
        task_id: String,
        what_holds: String,
    },
    Failed {
        task_id: String,
        reason: String,
    },
}

fn main() -> Result<()> {
    let args = RosNode::args_from_env()?;
    let (mut node, params) =
        RosNode::with_parameters("task_planner", args, &TaskPlannerParams::default())?;
    let backend = params.backend()?;

    let instruction_sub =
        node.subscription::<std_msgs::String>("instruction", qos::instruction())?;
    let status_sub = node.subscription::<apm::TaskStatus>("task_status", qos::task_status())?;
    let scene_sub = node.subscription::<apm::Scene>("scene", qos::scene())?;
    let subgoals_pub = node.publisher::<apm::SubgoalArray>("subgoals", qos::subgoals())?;
    let status_pub = node.publisher::<apm::TaskStatus>("task_status", qos::task_status())?;
    let review_pub = node.publisher::<apm::SubgoalArray>("plan_review", qos::plan_review())?;
    let stop_sub = node.subscription::<std_msgs::Empty>("stop", qos::instruction())?;
    let stop_srv = node.service_server::<std_srvs::Trigger>("stop")?;
    let approve_srv = node.service_server::<std_srvs::Trigger>("approve_plan")?;
    let reject_srv = node.service_server::<std_srvs::Trigger>("reject_plan")?;
    let action: ExecuteInstruction = node.action_server(
        "execute_instruction",
        "arm_planner_msgs",
        "ExecuteInstruction",
    )?;
    node.spawn_background()?;

    // The worker owns the planner and the latest scene; the main loop never waits on it.
    let (job_tx, job_rx) = mpsc::channel::<Job>();
    let (scene_tx, scene_rx) = mpsc::channel::<Scene>();
    let (done_tx, done_rx) = mpsc::channel::<Planned>();
    let scene_timeout = Duration::from_secs_f64(params.scene_timeout);
    std::thread::Builder::new()
        .name("planner".into())
        .spawn(move || {
            let mut scene: Option<Scene> = None;
            for job in job_rx {
                let deadline = Instant::now() + scene_timeout;
                loop {
                    while let Ok(s) = scene_rx.try_recv() {
                        scene = Some(s);
                    }
                    if scene.is_some() || Instant::now() >= deadline {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
                let outcome = match &scene {
                    None => Planned::Failed {
                        task_id: job.task_id,
                        reason: "no /scene received: nothing to plan against".into(),
                    },
                    Some(scene) => match backend.plan(&job.instruction, scene) {
                        Ok(planned) if planned.already_done.is_some() => Planned::Done {
                            task_id: job.task_id,
                            what_holds: planned.already_done.unwrap_or_default(),
                        },
                        Ok(planned) => Planned::Plan {
                            task_id: job.task_id,
                            instruction: job.instruction,
                            by: if planned.note.is_empty() {
                                format!("the {} planner", planned.planner)
                            } else {
                                format!("the {} planner ({})", planned.planner, planned.note)
                            },
                            planner: planned.planner.name(),
                            plan: planned.plan,
                        },
                        Err(e) => Planned::Failed {
                            task_id: job.task_id,
                            reason: e.to_string(),
                        },
                    },
                };
                if done_tx.send(outcome).is_err() {
                    break;
                }
            }
        })?;

    let own_statuses = std::cell::RefCell::new(Vec::<apm::TaskStatus>::new());
    let publish = |out: Vec<Output>| {
        for o in out {
            match o {
                Output::Status {
                    task_id,
                    state,
                    total_subgoals,
                    message,
                } => {
                    if state == TaskState::Failed {
                        tracing::warn!("task {task_id} failed: {message}");
                    }
                    let msg =
                        task_status(header(&node, ""), &task_id, state, total_subgoals, message);
                    if let Err(e) = status_pub.publish(msg.clone()) {
                        tracing::warn!("/task_status: {e:?}");
                    }
                    // DDS does not hand a node its own samples back: the goals follow them
                    // from here.
                    own_statuses.borrow_mut().push(msg);
                    if state.is_terminal() {
                        arm_planner_runtime::memory::release_free_memory();
                    }
                }
                Output::Plan {
                    task_id,
                    instruction,
                } => {
                    let _ = job_tx.send(Job {
                        task_id,
                        instruction,
                    });
                }
                // Published from the main loop, which holds the life cycle (its plan).
                Output::Review { .. } => {}
            }
        }
    };
    let session = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let mut life: TaskLifecycle<apm::SubgoalArray> =
        TaskLifecycle::new(params.lifecycle(), session);
    let mut goals: Goals = GoalBook::new(KEEP_FINISHED_GOALS, MAX_FINISHED_GOALS);
    // The scene when each goal was accepted, to tell which block its task moved.
    let mut start_scenes: BTreeMap<GoalUuid, Option<Scene>> = BTreeMap::new();
    // The plan of each goal's task, for its result.
    let mut goal_plans: BTreeMap<String, apm::SubgoalArray> = BTreeMap::new();
    let mut latest_scene: Option<Scene> = None;
    // The task whose plan /plan_review shows.
    let mut reviewing: Option<String> = None;
    let now_ns = || node.ros().time_now().to_nanos();
    let shutdown = node.shutdown();
    let changes = node.parameter_changes();
    tracing::info!("waiting for /instruction and /execute_instruction goals");
    while !shutdown.requested() {
        let mut idle = true;
        if changes.try_recv().is_ok() {
            while changes.try_recv().is_ok() {}
            let p = node.parameters::<TaskPlannerParams>()?;
            life.set_executor_wait(Duration::from_secs_f64(p.executor_wait));
        }
        while let Ok(Some((msg, _))) = scene_sub.take() {
            let scene = convert::scene(&msg);
            latest_scene = Some(scene.clone());
            let _ = scene_tx.send(scene);
            idle = false;
        }
        // The operator's stop wins over everything else this round. This node is /stop's
        // only subscriber on purpose: a one-shot publish (`ros2 topic pub --once`) to a
        // topic with two ros2-client subscribers can be lost (vendor/README.md); the
        // executor follows through the CANCELLED statuses, within milliseconds.
        while let Ok(Some(_)) = stop_sub.take() {
            idle = false;
            let (ids, out) = life.stop("stopped by the operator (/stop topic)");
            tracing::warn!("/stop: cancelled {ids:?}");
            publish(out);
        }
        while let Ok(Some((req, _))) = stop_srv.receive_request() {
            idle = false;
            let (ids, out) = life.stop("stopped by the operator (/stop service)");
            tracing::warn!("/stop service: cancelled {ids:?}");
            publish(out);
            let message = if ids.is_empty() {
                "stopped: no task was going".to_string()
            } else {
                format!("stopped: cancelled {}", ids.join(", "))
            };
            respond(&stop_srv, req, true, message);
        }
        while let Ok(Some((req, _))) = approve_srv.receive_request() {
            idle = false;
            match life.approve(Instant::now()) {
                Ok(id) => respond(
                    &approve_srv,
                    req,
                    true,
                    format!("approved the plan of {id}: it is executed as shown on /plan_review"),
                ),
                Err(e) => respond(&approve_srv, req, false, e),
            }
        }
        while let Ok(Some((req, _))) = reject_srv.receive_request() {
            idle = false;
            match life.reject() {
                Ok((id, out)) => {
                    publish(out);
                    respond(&reject_srv, req, true, format!("rejected the plan of {id}"));
                }
                Err(e) => respond(&reject_srv, req, false, e),
            }
        }
        while let Ok(Some((req, goal))) = action.receive_goal() {
            idle = false;
            let uuid = goal_bytes(&goal.goal_id);
            let g = goal.goal.0;
            let accepted = !goals.knows(&uuid) && !g.instruction.trim().is_empty();
            let stamp = now_ns();
            let response = SendGoalResponse {
                accepted,
                stamp: DdsTime::from_nanos(stamp),
            };
            if let Err(e) = action.send_goal_response(req, response) {
                tracing::warn!("/execute_instruction goal response: {e:?}");
            }
            if !accepted {
                tracing::warn!(
                    "/execute_instruction: goal {:?} refused (an empty instruction or a repeated goal id)",
                    goal.goal_id
                );
                continue;
            }
            let options = GoalOptions {
                require_approval: g.require_approval,
                plan_only: g.plan_only,
            };
            let (task_id, out) = life.on_goal(&g.instruction, options);
            tracing::info!("/execute_instruction: goal {:?} is {task_id}", goal.goal_id);
            goals.accept(uuid, task_id, stamp);
            start_scenes.insert(uuid, latest_scene.clone());
            publish(out);
        }
        while let Ok(Some((req, cancel))) = action.receive_cancel_request() {
            idle = false;
            let info = cancel.goal_info;
            let decision =
                goals.on_cancel_request(&goal_bytes(&info.goal_id), info.stamp.to_nanos());
            for task in &decision.tasks {
                publish(life.cancel(task, "cancelled by the action client"));
            }
            let response = CancelGoalResponse {
                return_code: match decision.return_code {
                    0 => CancelGoalResponseEnum::None,
                    1 => CancelGoalResponseEnum::Rejected,
                    2 => CancelGoalResponseEnum::UnknownGoal,
                    _ => CancelGoalResponseEnum::GoalTerminated,
                },
                goals_canceling: decision
                    .canceling
                    .iter()
                    .map(|(u, stamp)| GoalInfo {
                        goal_id: goal_id(*u),
                        stamp: DdsTime::from_nanos(*stamp),
                    })
                    .collect(),
            };
            if let Err(e) = action.send_cancel_response(req, response) {
                tracing::warn!("/execute_instruction cancel response: {e:?}");
            }
        }
        while let Ok(Some((req, r))) = action.receive_result_request() {
            idle = false;
            if let Some((req, code, result)) = goals.on_result_request(req, &goal_bytes(&r.goal_id))
            {
                send_result(&action, req, code, result);
            }
        }
        while let Ok(Some((msg, _))) = instruction_sub.take() {
            idle = false;
            publish(life.on_instruction(&msg.data));
        }
        while let Ok(outcome) = done_rx.try_recv() {
            idle = false;
            match outcome {
                Planned::Failed { task_id, reason } => {
                    publish(life.on_planning_failed(&task_id, reason))
                }
                Planned::Done {
                    task_id,
                    what_holds,
                } => publish(life.on_already_done(&task_id, &what_holds)),
                Planned::Plan {
                    task_id,
                    instruction,
                    plan,
                    planner,
                    by,
                } => {
                    let msg = subgoal_array(
                        header(&node, "base_link"),
                        &task_id,
                        &instruction,
                        planner,
                        &plan.subgoals,
                    );
                    if goals.goal_of(&task_id).is_some() {
                        goal_plans.insert(task_id.clone(), msg.clone());
                    }
                    publish(life.on_planned(&task_id, msg, plan.len() as u32, by, Instant::now()));
                }
            }
        }
        // Only the executor reports EXECUTING or an end (the lifecycle ignores PLANNING).
        let mut statuses: Vec<apm::TaskStatus> = own_statuses.borrow_mut().drain(..).collect();
        while let Ok(Some((st, _))) = status_sub.take() {
            life.on_task_status(&st.task_id, convert::task_state(st.state), Instant::now());
            statuses.push(st);
        }
        for st in &statuses {
            let Some(progress) = goal_messages::progress(st) else {
                continue;
            };
            let Some(update) = goals.on_status(&st.task_id, progress, Instant::now()) else {
                continue;
            };
            if let Some(fb) = &update.feedback {
                let msg = Wire(goal_messages::feedback(&update.task_id, fb));
                if let Err(e) = action.send_feedback(goal_id(update.goal), msg) {
                    tracing::warn!("/execute_instruction feedback: {e:?}");
                }
            }
            if let Some(end) = &update.ended {
                let before = start_scenes.remove(&update.goal).flatten();
                let mut result = goal_messages::result(
                    &update.task_id,
                    end,
                    before.as_ref(),
                    latest_scene.as_ref(),
                );
                result.plan = goal_plans.remove(&update.task_id).unwrap_or_default();
                for (req, state, result) in goals.set_result(&update.goal, result) {
                    send_result(&action, req, state as i8, result);
                }
            }
        }
        goals.expire(Instant::now());
        if let Some(list) = goals.take_status_list() {
            if let Err(e) = action.send_goal_statuses(goal_messages::status_array(&list)) {
                tracing::warn!("/execute_instruction status: {e:?}");
            }
        }
        if life.is_busy() {
            idle = false;
        }
        // /subgoals is volatile: a plan published before rl_planner is matched would be
        // lost, so the lifecycle holds it until one is.
        let matched = node.matched_subscriptions(&subgoals_pub) > 0;
        let out = life.tick(Instant::now(), matched, |msg| {
            subgoals_pub
                .publish(msg.clone())
                .map_err(|e| format!("{e:?}"))
        });
        for o in &out {
            if let Output::Review { task_id } = o {
                if let Some(plan) = life.plan_of(task_id) {
                    if let Err(e) = review_pub.publish(plan.clone()) {
                        tracing::warn!("/plan_review: {e:?}");
                    }
                    reviewing = Some(task_id.clone());
                }
            }
        }
        // A review that ended (approved, rejected, cancelled, timed out) leaves an empty plan
        // of its task on the latched topic, so nobody reviews a plan that is gone.
        if let Some(task_id) = reviewing.take_if(|id| life.under_review() != Some(id.as_str())) {
            let ended = apm::SubgoalArray {
                header: header(&node, "base_link"),
                task_id,
                ..Default::default()
            };
            if let Err(e) = review_pub.publish(ended) {
                tracing::warn!("/plan_review: {e:?}");
            }
        }
        publish(out);
        if idle {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    // Nothing of these was executed; say so rather than leave them PLANNING forever.
    let abandoned = life.shut_down();
    let any = !abandoned.is_empty();
    publish(abandoned);
    if any {
        // Reliable delivery needs the writer alive a little longer than the publish call.
        std::thread::sleep(Duration::from_millis(300));
    }
    tracing::info!("task_planner stopping");
    Ok(())
}

fn respond(
    server: &ServiceServer<std_srvs::Trigger>,
    req: RmwRequestId,
    success: bool,
    message: String,
) {
    if !success {
        tracing::warn!("{message}");
    }
    if let Err(e) = server.send_response(req, Wire(std_srvs::TriggerResponse { success, message }))
    {
        tracing::warn!("service response: {e:?}");
    }
}

fn send_result(
    action: &ExecuteInstruction,
    req: RmwRequestId,
    code: i8,
    result: apm::ExecuteInstructionResult,
) {
    let response = GetResultResponse {
        status: goal_messages::goal_status(code),
        result: Wire(result),
    };
    if let Err(e) = action.send_result(req, response) {
        tracing::warn!("/execute_instruction result: {e:?}");
    }
}
