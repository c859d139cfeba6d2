//! `instruct`: sends one instruction on /instruction, as `ros2 topic pub` would, and
//! follows /task_status for it to the end. Exit code 0 on SUCCEEDED, 1 on FAILED or
//! CANCELLED, 2 on a timeout or when no planner is listening.
//!
//!   instruct "pick up the red block and put it in the blue bin" [--timeout 120] [--json]
//!            [--path-png run.png]
//!
//! With --path-png it also records the tool's path (forward kinematics of /joint_states on
//! the URDF from /robot_description) and draws it over the scene.

use arm_planner_msgs::convert::{stamp_secs, task_state_name};
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use arm_planner_msgs::{arm_planner_msgs as apm, sensor_msgs, std_msgs};
use arm_planner_runtime::{qos, NodeConfig, RosArgs, RosNode};

mod path_plot;

/// Turns /joint_states into TCP positions with the executor's own URDF.
struct TcpTracker {
    kinematics: Option<(arm_model::ArmKinematics, [String; arm_model::ARM_DOF])>,
    samples: Vec<path_plot::PathSample>,
}

impl TcpTracker {
    fn on_description(&mut self, urdf: &str) {
        match arm_model::RobotModel::from_urdf_str(
            urdf,
            "/robot_description",
            arm_model::BASE_LINK,
            arm_model::TCP_LINK,
        ) {
            Ok(model) => {
                let names = std::array::from_fn(|i| model.arm_joint(i).name.clone());
                self.kinematics = Some((arm_model::ArmKinematics::new(&model), names));
            }
            Err(e) => eprintln!("/robot_description: {e}; no path will be drawn"),
        }
    }

    fn on_joints(&mut self, msg: &sensor_msgs::JointState, t: f64) {
        let Some((kin, names)) = &self.kinematics else {
            return;
        };
        let mut q = [0.0; arm_model::ARM_DOF];
        for (i, n) in names.iter().enumerate() {
            match msg
                .name
                .iter()
                .position(|m| m == n)
                .and_then(|k| msg.position.get(k))
            {
                Some(v) if v.is_finite() => q[i] = *v,
                _ => return,
            }
        }
        let p = kin.tcp_position(&q);
        self.samples.push((t, [p.x, p.y, p.z]));
    }
}

/// Where each block is: its centre and the bin it is in, if any.
fn block_places(scene: &apm::Scene) -> Vec<(String, [f64; 3], Option<String>)> {
    let bins: Vec<&apm::SceneObject> = scene
        .objects
        .iter()
        .filter(|o| o.kind == apm::SceneObject::KIND_BIN)
        .collect();
    scene
        .objects
        .iter()
        .filter(|o| o.kind == apm::SceneObject::KIND_BLOCK)
        .map(|b| {
            let p = &b.pose.position;
            let inside = bins.iter().find(|bin| {
                let c = &bin.pose.position;
                (p.x - c.x).abs() < bin.size.x / 2.0
                    && (p.y - c.y).abs() < bin.size.y / 2.0
                    && p.z < c.z + bin.size.z / 2.0
            });
            (
                b.id.clone(),
                [p.x, p.y, p.z],
                inside.map(|bin| bin.id.clone()),
            )
        })
        .collect()
}

const USAGE: &str = "usage: instruct \"<instruction>\" [--timeout SECONDS] [--json] [--path-png FILE] [--ros-args ...]

Publishes the instruction on /instruction (task_planner plans it, rl_planner executes it),
prints the plan and each sub-goal from /task_status, then the outcome and where every block
ended up. Exit code 0 on SUCCEEDED, 1 on FAILED or CANCELLED, 2 on timeout. --path-png draws
the tool's path over the scene.";

fn main() -> Result<()> {
    let mut words = Vec::new();
    let mut timeout = 120.0;
    let mut json = false;
    let mut path_png: Option<String> = None;
    let mut ros: Vec<String> = vec!["instruct".into()];
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--timeout" => {
                timeout = it
                    .next()
                    .and_then(|v| v.parse().ok())
                    .ok_or_else(|| anyhow::anyhow!("--timeout needs seconds"))?
            }
            "--json" => json = true,
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(());
            }
            "--path-png" => {
                path_png = Some(
                    it.next()
                        .ok_or_else(|| anyhow::anyhow!("--path-png needs a file"))?,
                )
            }
            "--ros-args" => {
                ros.push(a);
                ros.extend(it.by_ref());
            }
            _ => words.push(a),
        }
    }
    let text = words.join(" ");
    if text.trim().is_empty() {
        bail!("{USAGE}");
    }
    let args = RosArgs::parse(ros)?;
    arm_planner_runtime::logging::init(args.log_level, args.stdout_logs.unwrap_or(false));
    let mut node = RosNode::start(NodeConfig::new("instruct", vec![], args)?)?;
    let status_sub = node.subscription::<apm::TaskStatus>("task_status", qos::task_status())?;
    let scene_sub = node.subscription::<apm::Scene>("scene", qos::scene())?;
    let description_sub =
        node.subscription::<std_msgs::String>("robot_description", qos::robot_description())?;
    let joint_sub =
        node.subscription::<sensor_msgs::JointState>("joint_states", qos::joint_states())?;
    let mut tracker = TcpTracker {
        kinematics: None,
        samples: Vec::new(),
    };
    let mut scene: Option<apm::Scene> = None;
    let publisher = node.publisher::<std_msgs::String>("instruction", qos::instruction())?;
    node.spawn_background()?;
    // Wait for the planner and for an executor on /subgoals (before this command's own
    // reader exists, any reader there is rl_planner's): a plan handed over to nobody is lost.
    let start = Instant::now();
    loop {
        let planner = node.matched_subscriptions(&publisher) > 0;
        let executor = node.topic_subscriptions("subgoals")? > 0;
        if planner && executor {
            break;
        }
        if start.elapsed() > Duration::from_secs(20) {
            let missing = if planner {
                "no executor (rl_planner) is subscribed to /subgoals"
            } else {
                "no task_planner is listening on /instruction"
            };
            eprintln!("{missing}");
            std::process::exit(2);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let plan_sub = node.subscription::<apm::SubgoalArray>("subgoals", qos::subgoals())?;
    // Let discovery settle: a recorder or monitor on these topics can be matched before
    // task_planner and rl_planner are, and a volatile message sent then is lost to them.
    std::thread::sleep(Duration::from_millis(1000));
    // Statuses are latched (transient local): skip those from before this instruction.
    let sent_at = stamp_secs(&node.now()) - 0.5;
    publisher
        .publish(std_msgs::String { data: text.clone() })
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let sent = Instant::now();
    println!("instruction: {text}");
    let mut task_id: Option<String> = None;
    let deadline = Instant::now() + Duration::from_secs_f64(timeout);
    let mut last_line = String::new();
    // Safety net for the same race: no PLANNING for this instruction within 3 s means
    // task_planner did not receive it (it answers at once), so it is sent once more.
    let mut resent = false;
    // task_planner re-sends a plan until rl_planner reports on it: show it once.
    let mut plan_shown = false;
    while Instant::now() < deadline {
        if task_id.is_none() && !resent && sent.elapsed() > Duration::from_secs(3) {
            resent = true;
            eprintln!("no PLANNING status for the instruction after 3 s: sending it again");
            publisher
                .publish(std_msgs::String { data: text.clone() })
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        }
        while let Ok(Some((plan, _))) = plan_sub.take() {
            if !plan_shown && task_id.as_deref() == Some(plan.task_id.as_str()) {
                plan_shown = true;
                println!(
                    "plan from {} ({} sub-goals):",
                    plan.planner,
                    plan.subgoals.len()
                );
                for (i, s) in plan.subgoals.iter().enumerate() {
                    let p = &s.position;
                    match s.action_type.as_str() {
                        apm::Subgoal::MOVE_CART => println!(
                            "  {}. move_cart {} ({:.3}, {:.3}, {:.3})",
                            i + 1,
                            s.target_description,
                            p.x,
                            p.y,
                            p.z
                        ),
                        other => println!("  {}. {other}", i + 1),
                    }
                }
            }
        }
        while let Ok(Some((s, _))) = scene_sub.take() {
            scene = Some(s);
        }
        while let Ok(Some((d, _))) = description_sub.take() {
            if path_png.is_some() {
                tracker.on_description(&d.data);
            }
        }
        while let Ok(Some((j, _))) = joint_sub.take() {
            if path_png.is_some() {
                tracker.on_joints(&j, sent.elapsed().as_secs_f64());
            }
        }
        while let Ok(Some((st, _))) = status_sub.take() {
            if stamp_secs(&st.header.stamp) < sent_at {
                continue;
            }
            if task_id.is_none()
                && st.state == apm::TaskStatus::PLANNING
                && st.message.ends_with(text.trim())
            {
                task_id = Some(st.task_id.clone());
            }
            if task_id.as_deref() != Some(st.task_id.as_str()) {
                continue;
            }
            let line = format!(
                "[{}] {} {}/{}: {}",
                task_state_name(st.state),
                st.task_id,
                st.current_subgoal + 1,
                st.total_subgoals.max(1),
                st.message
            );
            if line != last_line {
                println!("{line}");
                last_line = line;
            }
            if st.state >= apm::TaskStatus::SUCCEEDED {
                let ok = st.state == apm::TaskStatus::SUCCEEDED;
                println!(
                    "{}: path {:.3} m, {:.2} s",
                    task_state_name(st.state),
                    st.path_length,
                    st.elapsed
                );
                // The scene a moment later, once a released block has settled.
                let settle = Instant::now() + Duration::from_millis(1500);
                while Instant::now() < settle {
                    while let Ok(Some((s, _))) = scene_sub.take() {
                        scene = Some(s);
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
                let places = scene.as_ref().map(block_places).unwrap_or_default();
                if let Some(file) = &path_png {
                    match path_plot::draw(
                        std::path::Path::new(file),
                        &text,
                        &tracker.samples,
                        scene.as_ref(),
                    ) {
                        Ok(()) => println!(
                            "tool path drawn in {file} ({} samples)",
                            tracker.samples.len()
                        ),
                        Err(e) => eprintln!("tool path not drawn: {e}"),
                    }
                }
                for (id, p, bin) in &places {
                    let place = bin
                        .as_ref()
                        .map(|b| format!("in {b}"))
                        .unwrap_or_else(|| "not in a bin".into());
                    println!("  {id} at ({:.3}, {:.3}, {:.3}): {place}", p[0], p[1], p[2]);
                }
                if json {
                    let blocks: Vec<_> = places
                        .iter()
                        .map(
                            |(id, p, bin)| serde_json::json!({"id": id, "position": p, "bin": bin}),
                        )
                        .collect();
                    println!(
                        "{}",
                        serde_json::json!({
                            "task_id": st.task_id, "state": task_state_name(st.state), "message": st.message,
                            "path_length": st.path_length, "elapsed": st.elapsed, "success": ok, "blocks": blocks,
                        })
                    );
                }
                std::process::exit(if ok { 0 } else { 1 });
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!("no end of the task within {timeout} s");
    std::process::exit(2);
}
