//! `soak`: many consecutive pick-and-place tasks on the running graph (sim_node, rl_planner,
//! task_planner with the offline planner, as separate processes over DDS), each on a new
//! random scene with its instruction in English or Chinese: one sim_node reset to each
//! scene through its `scene_file` parameter (`--scene-change reset`), or a new sim_node
//! per scene (`restart`). Watches every /joint_velocity_cmd on the wire for unsafe
//! commands and reports success, the memory of every long-lived node after each task, and
//! latency percentiles.
//!
//!   ROS_DOMAIN_ID=42 target/debug/soak --tasks 200 --out runs/soak
//!
//! Exit code 0 when no unsafe command was seen and no long-lived node grew past
//! `--memory-limit-mb`, 1 otherwise (2 on a set-up error).

use arm_planner_msgs::convert::{stamp_secs, task_state_name};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use arm_cell::AssetRoot;
use arm_model::{RobotModel, ARM_DOF, BASE_LINK, TCP_LINK};
use arm_planner_experiment::runner::{plan_checker, prepare, Rejection};
use arm_planner_experiment::soak::{
    bin_holding, percentiles, CommandCheck, ProcessMemory, SoakReport, SoakTask,
};
use arm_planner_experiment::{ExperimentConfig, ScenarioConfig};
use arm_planner_msgs::{arm_planner_msgs as apm, std_msgs};
use arm_planner_runtime::{qos, NodeConfig, RosArgs, RosNode};
use clap::Parser;

#[derive(Parser)]
#[command(
    about = "Consecutive pick-and-place tasks on the running graph, watched for unsafe commands"
)]
struct Args {
    #[arg(long, default_value_t = 200)]
    tasks: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long, default_value = "runs/soak")]
    out: PathBuf,
    /// Longest one task may take, instruction to end (s).
    #[arg(long, default_value_t = 120.0)]
    task_timeout: f64,
    /// How sim_node changes scenes between tasks.
    #[arg(long, value_enum, default_value_t = SceneChange::Reset)]
    scene_change: SceneChange,
    /// The most a long-lived node's memory (VmRSS) may grow from the first task to the
    /// last (MB); past it the soak fails.
    #[arg(long, default_value_t = 5.0)]
    memory_limit_mb: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum SceneChange {
    /// One sim_node for the whole soak, set to each scene through its parameter.
    Reset,
    /// A new sim_node process for each scene.
    Restart,
}

impl SceneChange {
    fn name(self) -> &'static str {
        match self {
            SceneChange::Reset => "reset",
            SceneChange::Restart => "restart",
        }
    }
}

/// The parameter files the nodes start with: the repository's params/, beside its assets.
fn params_dir() -> Result<PathBuf> {
    let assets = AssetRoot::locate()?;
    let dir = assets.dir().join("../params");
    if !dir.is_dir() {
        bail!(
            "no params/ folder beside the assets ({})",
            assets.dir().display()
        );
    }
    Ok(dir)
}

/// A node process, stopped by PID (SIGTERM, then SIGKILL) when dropped.
struct NodeProcess {
    name: String,
    child: Child,
}

impl NodeProcess {
    fn start(name: &str, extra: &[String], log: &Path) -> Result<Self> {
        let exe = std::env::current_exe()?
            .parent()
            .map(|d| d.join(name))
            .context("no folder for the node binaries")?;
        if !exe.exists() {
            bail!("{} not built: cargo build --workspace", exe.display());
        }
        let log = File::options().create(true).append(true).open(log)?;
        let child = Command::new(&exe)
            .arg("--ros-args")
            .arg("--params-file")
            .arg(params_dir()?.join(format!("{name}.yaml")))
            .args(extra)
            .env_remove("DEEPSEEK_API_KEY")
            .stdin(Stdio::null())
            .stdout(log.try_clone()?)
            .stderr(log)
            .spawn()
            .with_context(|| format!("starting {}", exe.display()))?;
        Ok(NodeProcess {
            name: name.into(),
            child,
        })
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    fn alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    fn stop(&mut self) {
        if !self.alive() {
            return;
        }
        let _ = Command::new("kill")
            .args(["-TERM", &self.pid().to_string()])
            .status();
        let end = Instant::now() + Duration::from_secs(5);
        while Instant::now() < end {
            if !self.alive() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        tracing::warn!("{} ignored SIGTERM: killing it", self.name);
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        self.stop();
    }
}

fn rss_kb(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.split_whitespace().next()?.parse().ok())
        })
        .unwrap_or(0)
}

fn objects(scene: &apm::Scene) -> Vec<(&str, &str, [f64; 3], [f64; 3])> {
    scene
        .objects
        .iter()
        .map(|o| {
            let p = &o.pose.position;
            (
                o.id.as_str(),
                o.kind.as_str(),
                [p.x, p.y, p.z],
                [o.size.x, o.size.y, o.size.z],
            )
        })
        .collect()
}

/// What the soak's own node sees of the graph.
struct Watch {
    node: RosNode,
    instruction: arm_planner_runtime::ros2_client::Publisher<std_msgs::String>,
    status: arm_planner_runtime::ros2_client::Subscription<apm::TaskStatus>,
    scene: arm_planner_runtime::ros2_client::Subscription<apm::Scene>,
    commands: arm_planner_runtime::ros2_client::Subscription<apm::JointVelocity>,
    check: CommandCheck,
    unsafe_examples: Vec<String>,
    unsafe_count: usize,
    commands_seen: usize,
    last_command: Option<Instant>,
    intervals_ms: Vec<f64>,
    latest_scene: Option<apm::Scene>,
}

impl Watch {
    /// Takes in the commands and scenes that arrived; `active`/`executing` as for the task.
    fn pump(&mut self, active: bool, executing: bool) {
        if !executing {
            // An interval spans one execution: the gap to the next task's first command is
            // not one (it made the maximum the time between tasks, ~2 s).
            self.last_command = None;
        }
        while let Ok(Some((c, _))) = self.commands.take() {
            self.commands_seen += 1;
            let now = Instant::now();
            if executing {
                if let Some(last) = self.last_command {
                    self.intervals_ms
                        .push(now.duration_since(last).as_secs_f64() * 1e3);
                }
                self.last_command = Some(now);
            } else {
                self.last_command = None;
            }
            if let Some(why) = self.check.unsafe_reason(&c.name, &c.velocity, active) {
                self.unsafe_count += 1;
                tracing::error!("unsafe /joint_velocity_cmd: {why}");
                if self.unsafe_examples.len() < 20 {
                    self.unsafe_examples.push(why);
                }
            }
        }
        while let Ok(Some((s, _))) = self.scene.take() {
            self.latest_scene = Some(s);
        }
    }
}

fn main() {
    match run() {
        Ok(clean) => std::process::exit(if clean { 0 } else { 1 }),
        Err(e) => {
            eprintln!("soak: {e:#}");
            std::process::exit(2);
        }
    }
}

fn run() -> Result<bool> {
    let args = Args::parse();
    let ros = RosArgs::parse(["soak"])?;
    arm_planner_runtime::logging::init(ros.log_level, ros.stdout_logs.unwrap_or(true));
    std::fs::create_dir_all(args.out.join("scenes"))?;
    let urdf = AssetRoot::locate()?.urdf();
    let model = RobotModel::from_urdf_file_with_chain(&urdf, BASE_LINK, TCP_LINK)?;
    let checker = plan_checker(&model);
    let config = ExperimentConfig {
        scenes: args.tasks,
        seed: args.seed,
        scenario: ScenarioConfig::default(),
        time_limit: args.task_timeout,
        settle: 1.5,
        methods: vec![],
        urdf: urdf.clone(),
        reach_policy: PathBuf::new(),
        pick_place_policy: PathBuf::new(),
    };

    let mut node = RosNode::start(NodeConfig::new("soak", vec![], ros)?)?;
    let status = node.subscription::<apm::TaskStatus>("task_status", qos::task_status())?;
    let scene = node.subscription::<apm::Scene>("scene", qos::scene())?;
    let commands = node.subscription::<apm::JointVelocity>("joint_velocity_cmd", qos::command())?;
    let instruction = node.publisher::<std_msgs::String>("instruction", qos::instruction())?;
    let sim_params = node.parameter_client("/sim_node")?;
    node.spawn_background()?;
    // Ctrl-C ends the soak after the task at hand, with the report of those run.
    let shutdown = node.shutdown();
    let mut w = Watch {
        node,
        instruction,
        status,
        scene,
        commands,
        check: CommandCheck {
            joints: (0..ARM_DOF)
                .map(|i| model.arm_joint(i).name.clone())
                .collect(),
            limits: (0..ARM_DOF)
                .map(|i| model.arm_joint(i).limits.velocity)
                .collect(),
        },
        unsafe_examples: vec![],
        unsafe_count: 0,
        commands_seen: 0,
        last_command: None,
        intervals_ms: vec![],
        latest_scene: None,
    };

    let logs = &args.out;
    let mut rl = NodeProcess::start("rl_planner", &[], &logs.join("rl_planner.log"))?;
    let mut tp = NodeProcess::start(
        "task_planner",
        &["-p".into(), "planner:=offline".into()],
        &logs.join("task_planner.log"),
    )?;
    let mut sim: Option<NodeProcess> = None;
    let started = Instant::now();
    let mut tasks: Vec<SoakTask> = Vec::new();
    let mut rejected: Vec<Rejection> = Vec::new();
    // VmRSS after each task of every long-lived node (sim_node too when it is kept).
    let mut memory_kb: Vec<(&str, Vec<u64>)> =
        vec![("rl_planner", vec![]), ("task_planner", vec![])];
    if args.scene_change == SceneChange::Reset {
        memory_kb.push(("sim_node", vec![]));
    }

    for index in 0..args.tasks {
        if shutdown.requested() {
            tracing::warn!("interrupted after {index} tasks: reporting those");
            break;
        }
        let (scenario, _, _) = prepare(index, &config, &model, &checker, &mut rejected)?;
        let scene_file = args.out.join(format!("scenes/{index:03}.yaml"));
        std::fs::write(&scene_file, scenario.scene_yaml())?;
        w.latest_scene = None;
        match (&sim, args.scene_change) {
            (Some(_), SceneChange::Reset) => {
                let path = std::fs::canonicalize(&scene_file)?;
                w.node
                    .set_remote_parameter(
                        &sim_params,
                        "scene_file",
                        path.display().to_string().into(),
                        Duration::from_secs(10),
                    )
                    .with_context(|| format!("task {index}: resetting sim_node's scene"))?;
            }
            _ => {
                if let Some(mut old) = sim.take() {
                    old.stop();
                }
                sim = Some(NodeProcess::start(
                    "sim_node",
                    &["-p".into(), format!("scene_file:={}", scene_file.display())],
                    &logs.join("sim_node.log"),
                )?);
            }
        }
        // The new scene on the wire (task_planner plans against the latest /scene).
        let want = scenario.object(&scenario.block).position;
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            w.pump(false, false);
            let fresh = w.latest_scene.as_ref().is_some_and(|s| {
                objects(s).iter().any(|(id, _, p, _)| {
                    *id == scenario.block && (0..2).all(|k| (p[k] - want[k]).abs() < 1e-3)
                })
            });
            if fresh && w.node.matched_subscriptions(&w.instruction) > 0 {
                break;
            }
            for p in [&mut rl, &mut tp] {
                if !p.alive() {
                    bail!("{} died (see {}/{}.log)", p.name, logs.display(), p.name);
                }
            }
            if shutdown.requested() {
                bail!("interrupted while waiting for task {index}'s scene");
            }
            if Instant::now() > deadline {
                bail!("task {index}: sim_node's scene or task_planner never appeared");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        // The scene reaches task_planner the same moment; a little margin for its worker.
        std::thread::sleep(Duration::from_millis(300));
        w.pump(false, false);

        let sent = Instant::now();
        let sent_stamp = stamp_secs(&w.node.now()) - 0.5;
        w.instruction
            .publish(std_msgs::String {
                data: scenario.instruction.clone(),
            })
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let mut task_id: Option<String> = None;
        let mut planned: Option<f64> = None;
        let mut executing = false;
        let mut end: Option<apm::TaskStatus> = None;
        let mut resent = false;
        let limit = Duration::from_secs_f64(args.task_timeout);
        while end.is_none() && sent.elapsed() < limit && !shutdown.requested() {
            if task_id.is_none() && !resent && sent.elapsed() > Duration::from_secs(3) {
                // Not even PLANNING: the instruction was lost in discovery; once more.
                resent = true;
                w.instruction
                    .publish(std_msgs::String {
                        data: scenario.instruction.clone(),
                    })
                    .map_err(|e| anyhow::anyhow!("{e:?}"))?;
            }
            while let Ok(Some((st, _))) = w.status.take() {
                if stamp_secs(&st.header.stamp) < sent_stamp {
                    continue;
                }
                if task_id.is_none()
                    && st.state == apm::TaskStatus::PLANNING
                    && st.message.ends_with(scenario.instruction.trim())
                {
                    task_id = Some(st.task_id.clone());
                }
                if task_id.as_deref() != Some(st.task_id.as_str()) {
                    continue;
                }
                if st.state == apm::TaskStatus::PLANNING
                    && st.message.contains("handed to execution")
                {
                    planned.get_or_insert(sent.elapsed().as_secs_f64());
                }
                executing = st.state == apm::TaskStatus::EXECUTING;
                if st.state >= apm::TaskStatus::SUCCEEDED {
                    end = Some(st);
                    executing = false;
                }
            }
            w.pump(true, executing);
            std::thread::sleep(Duration::from_millis(5));
        }
        let duration = sent.elapsed().as_secs_f64();
        // The block settles; commands stay "active" for a moment (topics are not ordered).
        let settle = Instant::now();
        while settle.elapsed() < Duration::from_millis(1500) {
            w.pump(settle.elapsed() < Duration::from_millis(300), false);
            std::thread::sleep(Duration::from_millis(10));
        }
        let block_in = w
            .latest_scene
            .as_ref()
            .and_then(|s| bin_holding(&scenario.block, objects(s)));
        let (state, message, path_length) = match &end {
            Some(st) => (
                task_state_name(st.state).to_string(),
                st.message.clone(),
                st.path_length,
            ),
            None => (
                "TIMEOUT".into(),
                format!("no end within {} s", args.task_timeout),
                0.0,
            ),
        };
        let success = state == "SUCCEEDED" && block_in.as_deref() == Some(scenario.bin.as_str());
        println!(
            "task {index:>3} {:<9} {:<7} {:5.1} s  {}{}",
            state,
            if success { "ok" } else { "FAILED" },
            duration,
            scenario.instruction,
            if success {
                String::new()
            } else {
                format!(" — {message} (block in {block_in:?})")
            }
        );
        tasks.push(SoakTask {
            index,
            seed: scenario.seed,
            instruction: scenario.instruction.clone(),
            block: scenario.block.clone(),
            bin: scenario.bin.clone(),
            task_id: task_id.unwrap_or_default(),
            state,
            message,
            success,
            block_in,
            planning_latency: planned,
            duration,
            path_length,
        });
        for (node, samples) in &mut memory_kb {
            let pid = match *node {
                "rl_planner" => rl.pid(),
                "task_planner" => tp.pid(),
                _ => sim.as_ref().map_or(0, NodeProcess::pid),
            };
            samples.push(rss_kb(pid));
        }
    }
    let memory: Vec<ProcessMemory> = memory_kb
        .into_iter()
        .filter_map(|(node, samples)| ProcessMemory::from_samples(node, samples))
        .collect();
    let memory_limit_kb = (args.memory_limit_mb * 1024.0).round() as u64;
    let succeeded = tasks.iter().filter(|t| t.success).count();
    let planning: Vec<f64> = tasks.iter().filter_map(|t| t.planning_latency).collect();
    let durations: Vec<f64> = tasks.iter().map(|t| t.duration).collect();
    let report = SoakReport {
        tasks_run: tasks.len(),
        succeeded,
        success_rate: succeeded as f64 / tasks.len().max(1) as f64,
        unsafe_commands: w.unsafe_count,
        unsafe_examples: w.unsafe_examples.clone(),
        commands_seen: w.commands_seen,
        memory,
        memory_limit_kb,
        scene_change: args.scene_change.name().into(),
        planning_latency_s: percentiles(&planning),
        task_duration_s: percentiles(&durations),
        command_interval_ms: percentiles(&w.intervals_ms),
        failures: tasks
            .iter()
            .filter(|t| !t.success)
            .map(|t| {
                format!(
                    "task {} ({}): {} {}",
                    t.index, t.instruction, t.state, t.message
                )
            })
            .collect(),
        wall_time_s: started.elapsed().as_secs_f64(),
        tasks,
    };
    drop(sim);
    drop(rl);
    drop(tp);
    let json = serde_json::to_string_pretty(&report)?;
    std::fs::write(args.out.join("soak.json"), &json)?;
    println!(
        "soak: {} tasks, {} succeeded ({:.1} %), {} unsafe commands of {} seen",
        report.tasks_run,
        report.succeeded,
        100.0 * report.success_rate,
        report.unsafe_commands,
        report.commands_seen
    );
    for m in &report.memory {
        println!(
            "  {} RSS {} kB after the first task, {} kB after the last ({:+} kB; trend {:+.0} kB per 100 tasks){}",
            m.node,
            m.rss_start_kb,
            m.rss_end_kb,
            m.growth_kb,
            m.trend_kb_per_100_tasks,
            if m.over(memory_limit_kb) {
                format!(" — over the limit of {memory_limit_kb} kB")
            } else {
                String::new()
            }
        );
    }
    let over: Vec<&str> = report
        .memory
        .iter()
        .filter(|m| m.over(memory_limit_kb))
        .map(|m| m.node.as_str())
        .collect();
    let p = |name: &str, x: &arm_planner_experiment::soak::Percentiles, unit: &str| {
        println!(
            "  {name}: p50 {:.3} p90 {:.3} p99 {:.3} max {:.3} {unit} (n = {})",
            x.p50, x.p90, x.p99, x.max, x.count
        )
    };
    p("planning latency", &report.planning_latency_s, "s");
    p("task duration", &report.task_duration_s, "s");
    p("command interval", &report.command_interval_ms, "ms");
    println!("report: {}", args.out.join("soak.json").display());
    // The summary line the soak test reads.
    println!(
        "{}",
        serde_json::json!({
            "tasks_run": report.tasks_run, "succeeded": report.succeeded,
            "unsafe_commands": report.unsafe_commands, "commands_seen": report.commands_seen,
            "memory": report.memory.iter().map(|m| serde_json::json!({
                "node": m.node, "rss_start_kb": m.rss_start_kb, "rss_end_kb": m.rss_end_kb,
                "growth_kb": m.growth_kb, "trend_kb_per_100_tasks": m.trend_kb_per_100_tasks,
            })).collect::<Vec<_>>(),
            "memory_limit_kb": memory_limit_kb, "nodes_over_memory_limit": over,
            "scene_change": report.scene_change,
            "planning_latency_s": report.planning_latency_s,
            "command_interval_ms": report.command_interval_ms,
        })
    );
    Ok(report.unsafe_commands == 0 && over.is_empty())
}
