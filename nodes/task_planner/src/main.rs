//! task_planner: /instruction (std_msgs/String) → a validated plan on /subgoals, with
//! /task_status PLANNING, then FAILED (with the reasons, nothing published) or handed to
//! execution. Planning (the LLM's HTTP round trips included) runs on a worker thread, outside
//! any async runtime, so the node keeps answering meanwhile. The task's life cycle is the
//! library's ([`TaskLifecycle`]); this wires it to the topics and the worker.
//!
//! The planner is chosen by the `planner` parameter (auto, offline, llm); see
//! `task_planner::backend` for the rules and for `llm.fallback_offline`.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::Result;
use arm_cell::{Scene, TaskState};
use arm_planner_msgs::convert::{self, subgoal_array, task_status};
use arm_planner_msgs::{arm_planner_msgs as apm, std_msgs};
use arm_planner_runtime::{header, qos, RosNode};
use task_planner::{Output, Plan, TaskLifecycle, TaskPlannerParams};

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
                    if let Err(e) = status_pub.publish(msg) {
                        tracing::warn!("/task_status: {e:?}");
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
            }
        }
    };
    let session = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let mut life: TaskLifecycle<apm::SubgoalArray> =
        TaskLifecycle::new(params.lifecycle(), session);
    let shutdown = node.shutdown();
    let changes = node.parameter_changes();
    tracing::info!("waiting for /instruction");
    while !shutdown.requested() {
        let mut idle = true;
        if changes.try_recv().is_ok() {
            while changes.try_recv().is_ok() {}
            let p = node.parameters::<TaskPlannerParams>()?;
            life.set_executor_wait(Duration::from_secs_f64(p.executor_wait));
        }
        while let Ok(Some((msg, _))) = scene_sub.take() {
            let _ = scene_tx.send(convert::scene(&msg));
            idle = false;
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
                    life.on_planned(&task_id, msg, plan.len() as u32, by, Instant::now());
                }
            }
        }
        // Only the executor reports EXECUTING or an end (the lifecycle ignores PLANNING).
        while let Ok(Some((st, _))) = status_sub.take() {
            life.on_task_status(&st.task_id, convert::task_state(st.state), Instant::now());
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
