//! task_planner: /instruction (std_msgs/String) → a validated plan on /subgoals, with
//! /task_status PLANNING, then FAILED (with the reasons, nothing published) or handed to
//! execution. Planning runs on a worker thread so the node keeps answering meanwhile.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::Result;
use arm_planner_msgs::{arm_planner_msgs as apm, geometry_msgs, std_msgs};
use arm_planner_runtime::{header, qos, ParamSpec, RosNode};
use task_planner::{ObjectKind, OfflinePlanner, Plan, SafetyLimits, SceneObjectView, SceneView};

fn specs() -> Vec<ParamSpec> {
    let d = SafetyLimits::default();
    vec![
        ParamSpec::new(
            "planner",
            "offline",
            "Planner backend: offline (deterministic, no network)",
        )
        .read_only(),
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

/// The planner's view of an arm_planner_msgs/Scene; objects of unknown kind are skipped.
fn scene_view(msg: &apm::Scene) -> SceneView {
    let objects = msg
        .objects
        .iter()
        .filter_map(|o| {
            let kind: ObjectKind = o.kind.parse().ok()?;
            let p = &o.pose.position;
            Some(SceneObjectView::new(
                o.id.clone(),
                kind,
                o.color.clone(),
                [p.x, p.y, p.z],
                [o.size.x, o.size.y, o.size.z],
            ))
        })
        .collect();
    SceneView::new(objects)
}

fn subgoals_msg(plan: &Plan) -> Vec<apm::Subgoal> {
    plan.subgoals
        .iter()
        .map(|s| apm::Subgoal {
            action_type: s.action_type.as_str().to_string(),
            target_description: s.target_description.clone(),
            position: geometry_msgs::Point {
                x: s.position[0],
                y: s.position[1],
                z: s.position[2],
            },
            tolerance: s.tolerance,
            speed_scale: s.speed_scale,
        })
        .collect()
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
        planner: String,
    },
    Failed {
        task_id: String,
        reason: String,
    },
}

fn main() -> Result<()> {
    let mut node = RosNode::from_env_args("task_planner", specs())?;
    let planner_name: String = node.param("planner")?;
    anyhow::ensure!(
        planner_name == "offline",
        "planner '{planner_name}' is not available (offline)"
    );
    let limits = SafetyLimits {
        min_z: node.param("safety.min_z")?,
        approach_height: node.param("safety.approach_height")?,
        workspace_min: xyz(node.param("safety.workspace_min")?, "safety.workspace_min")?,
        workspace_max: xyz(node.param("safety.workspace_max")?, "safety.workspace_max")?,
        max_reach: node.param("safety.max_reach")?,
        ..SafetyLimits::default()
    };
    let queue_size = node.param::<i64>("queue_size")? as usize;
    let max_len = node.param::<i64>("max_instruction_length")? as usize;

    let instruction_sub =
        node.subscription::<std_msgs::String>("instruction", qos::instruction())?;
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
            let planner = OfflinePlanner::new(limits);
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
                    Some(scene) => match planner.plan(&job.instruction, scene) {
                        Ok(plan) => Outcome::Planned {
                            task_id: job.task_id,
                            instruction: job.instruction,
                            plan,
                            planner: "offline".into(),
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
    tracing::info!("planning with the {planner_name} planner; waiting for /instruction");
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
            if let Err(mpsc::TrySendError::Full(job)) = job_tx.try_send(Job {
                task_id,
                instruction: text,
            }) {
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
            match outcome {
                Outcome::Failed { task_id, reason } => {
                    publish_status(status(&node, &task_id, apm::TaskStatus::FAILED, 0, reason));
                }
                Outcome::Planned {
                    task_id,
                    instruction,
                    plan,
                    planner,
                } => {
                    let subgoals = subgoals_msg(&plan);
                    let total = subgoals.len() as u32;
                    tracing::info!("{task_id}: {total} sub-goals from the {planner} planner");
                    let msg = apm::SubgoalArray {
                        header: header(&node, "base_link"),
                        task_id: task_id.clone(),
                        instruction,
                        planner,
                        subgoals,
                    };
                    if let Err(e) = subgoals_pub.publish(msg) {
                        publish_status(status(
                            &node,
                            &task_id,
                            apm::TaskStatus::FAILED,
                            total,
                            format!("cannot publish /subgoals: {e:?}"),
                        ));
                        continue;
                    }
                    // Still PLANNING with the count: rl_planner reports EXECUTING from here.
                    publish_status(status(
                        &node,
                        &task_id,
                        apm::TaskStatus::PLANNING,
                        total,
                        format!("planned {total} sub-goals; handed to execution"),
                    ));
                }
            }
        }
        if idle {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    tracing::info!("task_planner stopping");
    Ok(())
}

fn truncate(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        s.chars().take(n).chain("…".chars()).collect()
    }
}
