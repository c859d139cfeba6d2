//! `ros2 topic pub --once /instruction ...` arrives, every time. The bug: right after
//! another participant left (`ros2 topic echo --once /scene`, say), between 2 and 11 of
//! 10–15 such publishes reached task_planner. rustdds dropped DATA from a writer it had not
//! matched yet, and Fast DDS never sent it again before `pub --once` destroyed its writer
//! (vendor/README.md). Here rclpy does exactly that pattern, one process per participant,
//! 100 times, and task_planner must log every instruction.

mod support;

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use support::graph::{node, Monitor, PLANNING};
use support::{domain, rclpy, Proc};

const ROUNDS: usize = 100;

#[test]
fn a_one_shot_publish_right_after_another_participant_left_always_arrives() {
    let d = domain(110);
    // No scene: each instruction fails at once, so none waits in the queue.
    let _planner = node(
        "task_planner",
        d,
        &["-p", "planner:=offline", "-p", "scene_timeout:=0.0"],
    );
    // task_planner answers each instruction it takes with a PLANNING status that echoes
    // it; the monitor (rclpy, on the domain throughout) records them.
    let mut mon = Monitor::start(d);
    // Let task_planner's reader exist before the first publisher is made.
    std::thread::sleep(Duration::from_secs(2));
    let prefix = format!("one-shot-{}", std::process::id());
    let run = Proc::spawn(
        "one_shot",
        rclpy(
            "tests/rclpy/one_shot.py",
            &["run", &ROUNDS.to_string(), &prefix],
            d,
        ),
    );
    let report = run.wait_json(Duration::from_secs(900), |v| v.get("sent").is_some());
    let sent: Vec<String> = report["sent"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        sent.len(),
        ROUNDS,
        "every publisher matched task_planner's reader first: {report}"
    );
    let echoed = |mon: &Monitor| -> BTreeSet<String> {
        mon.of_kind("s")
            .filter(|e| e["state"] == PLANNING)
            .filter_map(|e| e["msg"].as_str())
            .filter_map(|m| m.strip_prefix("planning: "))
            .map(str::to_string)
            .collect()
    };
    let end = Instant::now() + Duration::from_secs(20);
    let mut received = echoed(&mon);
    while sent.iter().any(|t| !received.contains(t)) && Instant::now() < end {
        mon.record_for(Duration::from_millis(500));
        received = echoed(&mon);
    }
    let lost: Vec<&String> = sent.iter().filter(|t| !received.contains(*t)).collect();
    assert!(
        lost.is_empty(),
        "{} of {ROUNDS} one-shot instructions lost: {lost:?}",
        lost.len()
    );
}
