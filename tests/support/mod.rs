//! What the workspace-level tests share: the project's venv (real rclpy), a DDS domain
//! of their own, and child processes that are always stopped, by PID.

#![allow(dead_code)]

pub mod graph;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A ROS_DOMAIN_ID for one test: `offset` is unique per test in this repo, and
/// ARM_PLANNER_TEST_DOMAIN_BASE (set by scripts/test.sh) keeps concurrent runs apart.
pub fn domain(offset: u16) -> u16 {
    let base: u16 = std::env::var("ARM_PLANNER_TEST_DOMAIN_BASE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    (base + offset) % 200 + 1
}

/// Environment of a process taking part in a test: its domain, loopback-only discovery, no
/// DDS security unless the test adds it afterwards (tests/security.rs).
pub fn ros_env(cmd: &mut Command, domain: u16) -> &mut Command {
    cmd.env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("ROS_DISTRO", "jazzy")
        .env_remove("ROS_LOCALHOST_ONLY")
        .env_remove("ROS_SECURITY_ENABLE")
        .env_remove("ROS_SECURITY_STRATEGY")
        .env_remove("ROS_SECURITY_KEYSTORE")
        .env_remove("ROS_SECURITY_ENCLAVE_OVERRIDE")
}

/// A command that runs `python3 <script> <args>` inside the project's venv with
/// arm_planner_msgs on the path (scripts/setup.sh writes the env file).
pub fn rclpy(script: &str, args: &[&str], domain: u16) -> Command {
    let env_file = repo().join(".venv/arm_planner_env.sh");
    assert!(
        env_file.exists(),
        "{} missing: run scripts/setup.sh",
        env_file.display()
    );
    let mut cmd = Command::new("bash");
    cmd.arg("-c")
        .arg(r#"source "$0" && exec python3 -u "$@""#)
        .arg(env_file)
        .arg(repo().join(script))
        .args(args);
    ros_env(&mut cmd, domain);
    cmd
}

/// A child process killed by PID (SIGTERM, then SIGKILL) when dropped.
pub struct Proc {
    pub child: Child,
    pub name: String,
    lines: Receiver<String>,
}

impl Proc {
    pub fn spawn(name: &str, mut cmd: Command) -> Proc {
        cmd.stdin(Stdio::null());
        Self::spawn_keeping_stdin(name, cmd)
    }

    /// As [`Proc::spawn`], with stdin left as `cmd` has it (e.g. piped, taken by the caller).
    pub fn spawn_keeping_stdin(name: &str, mut cmd: Command) -> Proc {
        cmd.stderr(Stdio::inherit());
        Self::spawn_configured(name, cmd)
    }

    /// As [`Proc::spawn`], with its stderr (the node's log) written to `log`.
    pub fn spawn_logging_to(name: &str, mut cmd: Command, log: std::fs::File) -> Proc {
        cmd.stdin(Stdio::null()).stderr(log);
        Self::spawn_configured(name, cmd)
    }

    fn spawn_configured(name: &str, mut cmd: Command) -> Proc {
        cmd.stdout(Stdio::piped());
        let mut child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Proc {
            child,
            name: name.to_string(),
            lines,
        }
    }

    /// The next stdout line that parses as JSON and satisfies `pred`.
    pub fn wait_json(
        &self,
        timeout: Duration,
        pred: impl Fn(&serde_json::Value) -> bool,
    ) -> serde_json::Value {
        let end = Instant::now() + timeout;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    if let Ok(v) = serde_json::from_str::<serde_json::Value>(&line) {
                        if pred(&v) {
                            return v;
                        }
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    panic!("{}: no matching output within {timeout:?}", self.name)
                }
                Err(RecvTimeoutError::Disconnected) => {
                    panic!("{}: exited before the expected output", self.name)
                }
            }
        }
    }

    /// The next stdout line, or None after `timeout` or once the process closed stdout.
    pub fn next_line(&self, timeout: Duration) -> Option<String> {
        self.lines.recv_timeout(timeout).ok()
    }

    /// SIGKILL (no chance to clean up, as a crash) and reap.
    pub fn kill9(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// SIGTERM and wait; the exit status if it stopped within `timeout`.
    pub fn terminate(&mut self, timeout: Duration) -> Option<ExitStatus> {
        signal(self.child.id(), "TERM");
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Ok(Some(status)) = self.child.try_wait() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            if self.terminate(Duration::from_secs(3)).is_none() {
                let _ = self.child.kill();
                let _ = self.child.wait();
            }
        }
    }
}

/// The lines of a node's log at ERROR level.
pub fn error_lines(log: &str) -> Vec<&str> {
    log.lines().filter(|l| l.contains("ERROR")).collect()
}

pub fn signal(pid: u32, sig: &str) {
    let _ = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(pid.to_string())
        .status();
}

/// Run a one-shot rclpy script to completion (killed by PID at `timeout`); its JSON output.
pub fn run_rclpy(script: &str, args: &[&str], domain: u16, timeout: Duration) -> serde_json::Value {
    let mut cmd = rclpy(script, args, domain);
    let p = Proc::spawn(script, {
        cmd.stdout(Stdio::piped());
        cmd
    });
    p.wait_json(timeout, |_| true)
}

/// A JSON array of strings, as the rclpy scripts report names.
pub fn strings(v: &serde_json::Value) -> Vec<&str> {
    let items = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    items
        .iter()
        .map(|s| s.as_str().unwrap_or_else(|| panic!("not a string: {s}")))
        .collect()
}

/// A binary of the workspace. The root package's own come from cargo; the node crates'
/// from the same target folder, which `cargo build --workspace` (scripts/test.sh) fills.
pub fn bin(name: &str) -> PathBuf {
    if name == "interop_node" {
        return PathBuf::from(env!("CARGO_BIN_EXE_interop_node"));
    }
    let exe = std::env::current_exe().unwrap();
    // target/<profile>/deps/<test> -> target/<profile>/<name>
    let path = exe.parent().and_then(Path::parent).unwrap().join(name);
    assert!(
        path.exists(),
        "{} not built: run `cargo build --workspace` first (scripts/test.sh does)",
        path.display()
    );
    path
}
