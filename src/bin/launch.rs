//! `launch`: starts a node graph from a launch file (params/launch/*.yaml) as separate
//! processes, prefixes each line of their output with the node's name, stops them all on
//! Ctrl-C / SIGTERM, and stops the graph when a required node dies.
//!
//!   launch params/launch/sim.yaml [--set NODE.ARG=VALUE]... [-- extra args for every node]
//!
//! A launch file:
//!   nodes:
//!     - name: sim_node             # log prefix
//!       executable: sim_node       # next to this binary, or a path
//!       args: [--ros-args, --params-file, params/sim_node.yaml]
//!       required: true             # default: its death stops the graph
//!       env: { RUST_LOG: info }    # optional

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LaunchFile {
    nodes: Vec<NodeEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct NodeEntry {
    name: String,
    executable: String,
    #[serde(default)]
    args: Vec<String>,
    #[serde(default = "yes")]
    required: bool,
    #[serde(default)]
    env: BTreeMap<String, String>,
}

fn yes() -> bool {
    true
}

fn resolve_executable(name: &str) -> Result<PathBuf> {
    let p = Path::new(name);
    if p.components().count() > 1 {
        return Ok(p.to_path_buf());
    }
    let here = std::env::current_exe()?;
    let dir = here.parent().context("launch binary has no folder")?;
    let candidate = dir.join(name);
    if candidate.exists() {
        Ok(candidate)
    } else {
        bail!(
            "executable {name} not found next to {} (build the workspace first)",
            here.display()
        )
    }
}

fn pipe_lines(name: String, width: usize, reader: impl std::io::Read + Send + 'static) {
    std::thread::spawn(move || {
        let mut out = std::io::stdout();
        for line in BufReader::new(reader).lines().map_while(Result::ok) {
            let _ = writeln!(out, "[{name:<width$}] {line}");
        }
    });
}

fn terminate(children: &mut [(String, Child)], grace: Duration) {
    for (_, c) in children.iter() {
        // SIGTERM by PID: every node stops cleanly on it.
        send_signal(c.id(), libc::SIGTERM);
    }
    let end = Instant::now() + grace;
    for (name, c) in children.iter_mut() {
        loop {
            match c.try_wait() {
                Ok(Some(_)) | Err(_) => break,
                Ok(None) if Instant::now() < end => std::thread::sleep(Duration::from_millis(20)),
                Ok(None) => {
                    eprintln!("[launch] {name} ignored SIGTERM; killing it");
                    let _ = c.kill();
                    let _ = c.wait();
                    break;
                }
            }
        }
    }
}

// kill(2) has no safe wrapper in std; the only unsafe call of the workspace.
#[allow(unsafe_code)]
fn send_signal(pid: u32, signal: i32) {
    // SAFETY: kill(2) on a child's PID has no memory effects in this process.
    unsafe {
        libc::kill(pid as libc::pid_t, signal);
    }
}

const USAGE: &str =
    "usage: launch <launch.yaml> [--set NODE.ARG=VALUE]... [-- extra args for every node]

Starts every node of the launch file as its own process, prefixes their output with the
node's name, stops them all on Ctrl-C or SIGTERM, and stops the graph (exit 1) when a
required node dies. --set passes `-p ARG:=VALUE` to one node (e.g. task_planner.planner=llm).
The launch files of the project: params/launch/{sim,real_arm,standin}.yaml.";

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1).peekable();
    if args.peek().is_some_and(|a| a == "-h" || a == "--help") {
        println!("{USAGE}");
        return Ok(());
    }
    let file = args.next().context(USAGE)?;
    let mut extra = Vec::new();
    let mut sets: Vec<(String, String)> = Vec::new();
    while let Some(a) = args.next() {
        match a.as_str() {
            "--" => extra.extend(args.by_ref()),
            "--set" => {
                let v = args.next().context("--set needs NODE.ARG=VALUE")?;
                let (k, val) = v.split_once('=').context("--set needs NODE.ARG=VALUE")?;
                let (node, param) = k.split_once('.').context("--set needs NODE.ARG=VALUE")?;
                sets.push((node.to_string(), format!("{param}:={val}")));
            }
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(());
            }
            other => bail!("unknown argument {other:?}\n{USAGE}"),
        }
    }
    let text = std::fs::read_to_string(&file).with_context(|| format!("reading {file}"))?;
    let launch: LaunchFile =
        serde_yaml::from_str(&text).with_context(|| format!("launch file {file}"))?;
    if launch.nodes.is_empty() {
        bail!("launch file {file} starts no nodes");
    }
    let stop = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&stop))?;
    signal_hook::flag::register(signal_hook::consts::SIGTERM, Arc::clone(&stop))?;
    let width = launch.nodes.iter().map(|n| n.name.len()).max().unwrap_or(4);
    let mut children: Vec<(String, Child)> = Vec::new();
    let mut required = Vec::new();
    for n in &launch.nodes {
        let exe = resolve_executable(&n.executable)?;
        let mut cmd = Command::new(&exe);
        cmd.args(&n.args);
        let own: Vec<&String> = sets
            .iter()
            .filter(|(node, _)| *node == n.name)
            .map(|(_, p)| p)
            .collect();
        if !own.is_empty() {
            if !n.args.iter().any(|a| a == "--ros-args") {
                cmd.arg("--ros-args");
            }
            for p in own {
                cmd.args(["-p", p]);
            }
        }
        cmd.args(&extra)
            .envs(&n.env)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = match cmd.spawn() {
            Ok(c) => c,
            Err(e) => {
                terminate(&mut children, Duration::from_secs(3));
                bail!("starting {} ({}): {e}", n.name, exe.display());
            }
        };
        pipe_lines(n.name.clone(), width, child.stdout.take().expect("piped"));
        pipe_lines(n.name.clone(), width, child.stderr.take().expect("piped"));
        println!(
            "[{:<width$}] {} started (pid {})",
            "launch",
            n.name,
            child.id()
        );
        children.push((n.name.clone(), child));
        required.push(n.required);
    }
    let mut status = 0;
    'run: while !stop.load(Ordering::Relaxed) {
        for (i, (name, c)) in children.iter_mut().enumerate() {
            if let Ok(Some(s)) = c.try_wait() {
                eprintln!("[launch] {name} exited: {s}");
                if required[i] {
                    eprintln!("[launch] {name} is required: stopping the graph");
                    status = 1;
                    break 'run;
                }
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    terminate(&mut children, Duration::from_secs(5));
    println!("[{:<width$}] all nodes stopped", "launch");
    std::process::exit(status);
}
