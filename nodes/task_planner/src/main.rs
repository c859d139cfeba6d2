//! task_planner: /instruction (std_msgs/String) → a validated plan on /subgoals, with
//! /task_status PLANNING, then FAILED (with the reasons, nothing published) or handed to
//! execution. Planning (the LLM's HTTP round trips included) runs on a worker thread, outside
//! any async runtime, so the node keeps answering meanwhile.
//!
//! The planner is chosen by the `planner` parameter (auto, offline, llm); see
//! `task_planner::backend` for the rules and for `llm.fallback_offline`.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use arm_planner_msgs::{arm_planner_msgs as apm, std_msgs};
use arm_planner_runtime::{header, qos, ParamSpec, RosNode};
use task_planner::ros::{scene_view, subgoal_array};
use task_planner::{
    Backend, BackendKind, ExecutionSupervisor, LlmConfig, LlmSettings, Plan, PlannerChoice,
    PromptTemplates, SafetyLimits, SceneView, API_KEY_ENV, DEFAULT_MAX_REPAIRS,
};

/// A plan waiting for an executor to be matched on /subgoals.
struct PendingPlan {
    deadline: Instant,
    msg: apm::SubgoalArray,
    task_id: String,
    total: u32,
    by: String,
}

fn specs() -> Vec<ParamSpec> {
    let d = SafetyLimits::default();
    let llm = LlmConfig::default();
    vec![
        ParamSpec::new(
            "planner",
            "auto",
            "Planner backend: auto (llm when DEEPSEEK_API_KEY is set, else offline), offline \
             (deterministic, no network) or llm (alias deepseek)",
        )
        .read_only(),
        ParamSpec::new(
            "llm.base_url",
            llm.base_url.as_str(),
            "OpenAI-compatible API root; {base_url}/chat/completions is called",
        )
        .read_only(),
        ParamSpec::new(
            "llm.model",
            llm.model.as_str(),
            "Model name sent to the LLM server",
        )
        .read_only(),
        ParamSpec::new(
            "llm.timeout",
            llm.timeout.as_secs_f64(),
            "Timeout of one LLM request, connect to last byte (s)",
        )
        .read_only()
        .range(0.1, 600.0),
        ParamSpec::new(
            "llm.max_retries",
            llm.max_retries as i64,
            "Retries of one request after a timeout, a connection error, 429 or 5xx",
        )
        .read_only()
        .range(0.0, 10.0),
        ParamSpec::new(
            "llm.max_repairs",
            DEFAULT_MAX_REPAIRS as i64,
            "Repair rounds (errors fed back) after an invalid LLM plan before the task fails",
        )
        .read_only()
        .range(0.0, 10.0),
        ParamSpec::new(
            "llm.fallback_offline",
            false,
            "Plan with the offline planner when the LLM cannot be reached (never when its plan \
             is invalid)",
        )
        .read_only(),
        ParamSpec::new(
            "llm.json_mode",
            llm.json_mode,
            "Request response_format json_object (turn off for servers that reject it)",
        )
        .read_only(),
        ParamSpec::new(
            "llm.prompt_dir",
            "",
            "Folder with system.md, scene_template.md and few_shot.json; empty: the built-in \
             prompt (assets/prompts)",
        )
        .read_only(),
        ParamSpec::new(
            "executor_wait",
            5.0,
            "How long a finished plan waits for an executor (rl_planner) subscribed to /subgoals before the task fails (s)",
        )
        .range(0.0, 120.0),
        ParamSpec::new(
            "execution_silence_timeout",
            2.0,
            "A task handed to the executor fails when the executor says nothing about it for \
             this long (rl_planner repeats its status every status_period) (s)",
        )
        .read_only()
        .range(0.1, 600.0),
        ParamSpec::new(
            "handover_resend_period",
            0.5,
            "A handed-over plan the executor has not yet reported on is sent again this often, \
             until execution_silence_timeout fails the task; 0: sent once (s)",
        )
        .read_only()
        .range(0.0, 60.0),
        ParamSpec::new(
            "queue_size",
            8i64,
            "Instructions waiting to be planned; more are refused",
        )
        .read_only()
        .range(1.0, 1000.0),
        ParamSpec::new(
            "max_instruction_length",
            500i64,
            "Longest instruction accepted (characters)",
        )
        .read_only()
        .range(1.0, 10000.0),
        ParamSpec::new(
            "scene_timeout",
            5.0,
            "How long an instruction waits for a first /scene (s)",
        )
        .range(0.0, 60.0),
        ParamSpec::new("safety.min_z", d.min_z, "Lowest tool-centre-point z (m)").read_only(),
        ParamSpec::new(
            "safety.approach_height",
            d.approach_height,
            "Height of sideways moves and vertical approaches (m)",
        )
        .read_only(),
        ParamSpec::new(
            "safety.workspace_min",
            d.workspace_min.to_vec(),
            "Workspace box, lower corner (m)",
        )
        .read_only(),
        ParamSpec::new(
            "safety.workspace_max",
            d.workspace_max.to_vec(),
            "Workspace box, upper corner (m)",
        )
        .read_only(),
        ParamSpec::new(
            "safety.max_reach",
            d.max_reach,
            "Farthest horizontal reach of the tool (m)",
        )
        .read_only(),
    ]
}

fn xyz(v: Vec<f64>, name: &str) -> Result<[f64; 3]> {
    v.as_slice()
        .try_into()
        .map_err(|_| anyhow::anyhow!("{name} needs 3 values, got {}", v.len()))
}

struct Job {
    task_id: String,
    instruction: String,
}

enum Outcome {
    Planned {
        task_id: String,
        instruction: String,
        plan: Plan,
        planner: BackendKind,
        note: String,
    },
    Failed {
        task_id: String,
        reason: String,
    },
}

fn main() -> Result<()> {
    let mut node = RosNode::from_env_args("task_planner", specs())?;
    let limits = SafetyLimits {
        min_z: node.param("safety.min_z")?,
        approach_height: node.param("safety.approach_height")?,
        workspace_min: xyz(node.param("safety.workspace_min")?, "safety.workspace_min")?,
        workspace_max: xyz(node.param("safety.workspace_max")?, "safety.workspace_max")?,
        max_reach: node.param("safety.max_reach")?,
        ..SafetyLimits::default()
    };
    let backend = backend(&node, limits)?;
    let queue_size = node.param::<i64>("queue_size")? as usize;
    let max_len = node.param::<i64>("max_instruction_length")? as usize;

    let instruction_sub =
        node.subscription::<std_msgs::String>("instruction", qos::instruction())?;
    let status_sub = node.subscription::<apm::TaskStatus>("task_status", qos::task_status())?;
    let scene_sub = node.subscription::<apm::Scene>("scene", qos::scene())?;
    let subgoals_pub = node.publisher::<apm::SubgoalArray>("subgoals", qos::subgoals())?;
    let status_pub = node.publisher::<apm::TaskStatus>("task_status", qos::task_status())?;
    node.spawn_background()?;

    // The worker owns the planner and the latest scene; the main loop never waits on it.
    let (job_tx, job_rx) = mpsc::sync_channel::<Job>(queue_size);
    let (scene_tx, scene_rx) = mpsc::channel::<SceneView>();
    let (done_tx, done_rx) = mpsc::channel::<Outcome>();
    let scene_timeout = Duration::from_secs_f64(node.param("scene_timeout")?);
    std::thread::Builder::new()
        .name("planner".into())
        .spawn(move || {
            let mut scene: Option<SceneView> = None;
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
                    None => Outcome::Failed {
                        task_id: job.task_id,
                        reason: "no /scene received: nothing to plan against".into(),
                    },
                    Some(scene) => match backend.plan(&job.instruction, scene) {
                        Ok(planned) => Outcome::Planned {
                            task_id: job.task_id,
                            instruction: job.instruction,
                            plan: planned.plan,
                            planner: planned.planner,
                            note: planned.note,
                        },
                        Err(e) => Outcome::Failed {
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

    let status =
        |node: &RosNode, task_id: &str, state: u8, total: u32, message: String| apm::TaskStatus {
            header: header(node, ""),
            task_id: task_id.to_string(),
            state,
            current_subgoal: 0,
            total_subgoals: total,
            message,
            path_length: 0.0,
            elapsed: 0.0,
        };
    let publish_status = |msg: apm::TaskStatus| {
        if msg.state == apm::TaskStatus::FAILED {
            tracing::warn!("task {} failed: {}", msg.task_id, msg.message);
        }
        if let Err(e) = status_pub.publish(msg) {
            tracing::warn!("/task_status: {e:?}");
        }
    };
    let shutdown = node.shutdown();
    let session = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let mut count: u64 = 0;
    // Accepted and not yet planned (queued or on the worker): failed if the node stops.
    let mut planning: std::collections::BTreeSet<String> = std::collections::BTreeSet::new();
    let mut supervisor: ExecutionSupervisor<apm::SubgoalArray> = ExecutionSupervisor::new(
        Duration::from_secs_f64(node.param("execution_silence_timeout")?),
    )
    .resending_every(Duration::from_secs_f64(
        node.param("handover_resend_period")?,
    ));
    let mut pending: std::collections::VecDeque<PendingPlan> = std::collections::VecDeque::new();
    tracing::info!("waiting for /instruction");
    while !shutdown.requested() {
        let mut idle = true;
        while let Ok(Some((msg, _))) = scene_sub.take() {
            let _ = scene_tx.send(scene_view(&msg));
            idle = false;
        }
        while let Ok(Some((msg, _))) = instruction_sub.take() {
            idle = false;
            count += 1;
            let task_id = format!("task-{session}-{count}");
            let text = msg.data.trim().to_string();
            tracing::info!("{task_id}: instruction {:?}", truncate(&text, 120));
            publish_status(status(
                &node,
                &task_id,
                apm::TaskStatus::PLANNING,
                0,
                format!("planning: {}", truncate(&text, 120)),
            ));
            if text.chars().count() > max_len {
                let reason = format!(
                    "instruction is {} characters long; at most {max_len} are accepted",
                    text.chars().count()
                );
                publish_status(status(&node, &task_id, apm::TaskStatus::FAILED, 0, reason));
                continue;
            }
            planning.insert(task_id.clone());
            if let Err(mpsc::TrySendError::Full(job)) = job_tx.try_send(Job {
                task_id,
                instruction: text,
            }) {
                planning.remove(&job.task_id);
                let reason = format!("planner busy: {queue_size} instructions already waiting");
                publish_status(status(
                    &node,
                    &job.task_id,
                    apm::TaskStatus::FAILED,
                    0,
                    reason,
                ));
            }
        }
        while let Ok(outcome) = done_rx.try_recv() {
            idle = false;
            match &outcome {
                Outcome::Failed { task_id, .. } | Outcome::Planned { task_id, .. } => {
                    planning.remove(task_id)
                }
            };
            match outcome {
                Outcome::Failed { task_id, reason } => {
                    publish_status(status(&node, &task_id, apm::TaskStatus::FAILED, 0, reason));
                }
                Outcome::Planned {
                    task_id,
                    instruction,
                    plan,
                    planner,
                    note,
                } => {
                    let total = plan.len() as u32;
                    let by = if note.is_empty() {
                        format!("the {planner} planner")
                    } else {
                        format!("the {planner} planner ({note})")
                    };
                    tracing::info!("{task_id}: {total} sub-goals from {by}");
                    let msg = subgoal_array(
                        header(&node, "base_link"),
                        &task_id,
                        &instruction,
                        planner.name(),
                        &plan,
                    );
                    // /subgoals is volatile: a plan published before rl_planner is matched
                    // would be lost, so it waits (without blocking the loop) for one.
                    let wait = Duration::from_secs_f64(node.param::<f64>("executor_wait")?);
                    pending.push_back(PendingPlan {
                        deadline: Instant::now() + wait,
                        msg,
                        task_id,
                        total,
                        by,
                    });
                }
            }
        }
        if !pending.is_empty() {
            idle = false;
            let matched = node.matched_subscriptions(&subgoals_pub) > 0;
            while let Some(p) = pending.front() {
                if !matched && Instant::now() < p.deadline {
                    break;
                }
                let p = pending.pop_front().expect("front exists");
                if !matched {
                    publish_status(status(
                        &node,
                        &p.task_id,
                        apm::TaskStatus::FAILED,
                        p.total,
                        "no executor (rl_planner) is subscribed to /subgoals: nothing was executed"
                            .into(),
                    ));
                    continue;
                }
                if let Err(e) = subgoals_pub.publish(p.msg.clone()) {
                    publish_status(status(
                        &node,
                        &p.task_id,
                        apm::TaskStatus::FAILED,
                        p.total,
                        format!("cannot publish /subgoals: {e:?}"),
                    ));
                    continue;
                }
                supervisor.handed(&p.task_id, p.msg, Instant::now());
                // Still PLANNING with the count: rl_planner reports EXECUTING from here.
                publish_status(status(
                    &node,
                    &p.task_id,
                    apm::TaskStatus::PLANNING,
                    p.total,
                    format!(
                        "planned {} sub-goals with {}; handed to execution",
                        p.total, p.by
                    ),
                ));
            }
        }
        // Only the executor reports EXECUTING or an end; this node's own statuses about a
        // handed-over task are PLANNING.
        while let Ok(Some((st, _))) = status_sub.take() {
            if st.state != apm::TaskStatus::PLANNING {
                let finished = st.state >= apm::TaskStatus::SUCCEEDED;
                supervisor.on_executor_status(&st.task_id, finished, Instant::now());
            }
        }
        for lost in supervisor.silent(Instant::now()) {
            publish_status(status(
                &node,
                &lost.task_id,
                apm::TaskStatus::FAILED,
                0,
                lost.reason(),
            ));
        }
        for (task_id, msg) in supervisor.due_for_resend(Instant::now()) {
            tracing::info!("{task_id}: no word from the executor yet; plan sent again");
            if let Err(e) = subgoals_pub.publish(msg.clone()) {
                tracing::warn!("/subgoals: {e:?}");
            }
        }
        if idle {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    // Nothing of these was executed; say so rather than leave them PLANNING forever.
    let abandoned: Vec<(String, u32)> = planning
        .into_iter()
        .map(|id| (id, 0))
        .chain(pending.into_iter().map(|p| (p.task_id, p.total)))
        .collect();
    for (task_id, total) in &abandoned {
        publish_status(status(
            &node,
            task_id,
            apm::TaskStatus::FAILED,
            *total,
            "task_planner stopped before the plan was handed to execution: nothing was executed"
                .into(),
        ));
    }
    if !abandoned.is_empty() {
        // Reliable delivery needs the writer alive a little longer than the publish call.
        std::thread::sleep(Duration::from_millis(300));
    }
    tracing::info!("task_planner stopping");
    Ok(())
}

/// The planner the parameters ask for. The key is read here and only handed to the client;
/// the log says whether it is set, never what it is.
fn backend(node: &RosNode, limits: SafetyLimits) -> Result<Backend> {
    let choice: PlannerChoice = node.param::<String>("planner")?.parse()?;
    let config = LlmConfig {
        base_url: node.param("llm.base_url")?,
        model: node.param("llm.model")?,
        timeout: Duration::from_secs_f64(node.param("llm.timeout")?),
        max_retries: node.param::<i64>("llm.max_retries")? as u32,
        json_mode: node.param("llm.json_mode")?,
        ..LlmConfig::default()
    }
    .with_api_key_from_env(API_KEY_ENV);
    let (kind, why) = choice.resolve(config.api_key.is_some());
    if kind == BackendKind::Offline {
        tracing::info!("using the offline planner ({why})");
        return Ok(Backend::offline(limits));
    }
    let prompt_dir: String = node.param("llm.prompt_dir")?;
    let templates = if prompt_dir.trim().is_empty() {
        PromptTemplates::builtin()?
    } else {
        PromptTemplates::load(&PathBuf::from(prompt_dir.trim()))
            .with_context(|| format!("llm.prompt_dir {prompt_dir:?}"))?
    };
    let settings = LlmSettings {
        max_repairs: node.param::<i64>("llm.max_repairs")? as u32,
        fallback_offline: node.param("llm.fallback_offline")?,
        config,
    };
    let c = &settings.config;
    tracing::info!(
        "using the llm planner ({why}): model {} at {}, timeout {:?}, {} retries, {} repair \
         rounds; offline fallback when the LLM is unreachable: {}",
        c.model,
        c.endpoint(),
        c.timeout,
        c.max_retries,
        settings.max_repairs,
        if settings.fallback_offline {
            "on (llm.fallback_offline)"
        } else {
            "off, the task fails"
        }
    );
    Ok(Backend::llm(settings, templates, limits)?)
}

fn truncate(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        s.chars().take(n).chain("…".chars()).collect()
    }
}
