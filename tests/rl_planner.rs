//! rl_planner over real DDS: sim_node executes, an rclpy client publishes the plan and
//! follows /task_status, as task_planner or an operator's script would.

mod support;

use std::process::Command;
use std::time::Duration;

use serde_json::Value;
use support::{bin, domain, ros_env, run_rclpy, Proc};

const SCRIPT: &str = "tests/rclpy/executor_client.py";
const T: Duration = Duration::from_secs(90);
use support::graph::{FAILED, SUCCEEDED};

fn start(domain: u16) -> (Proc, Proc) {
    start_with(domain, &[])
}

/// sim_node and rl_planner, the latter with `rl_args` after its parameter file.
fn start_with(domain: u16, rl_args: &[&str]) -> (Proc, Proc) {
    let mut sim = Command::new(bin("sim_node"));
    sim.args(["--ros-args", "--params-file", "params/sim_node.yaml"]);
    ros_env(&mut sim, domain);
    let mut rl = Command::new(bin("rl_planner"));
    rl.args(["--ros-args", "--params-file", "params/rl_planner.yaml"])
        .args(rl_args);
    ros_env(&mut rl, domain);
    (Proc::spawn("sim_node", sim), Proc::spawn("rl_planner", rl))
}

fn final_state(r: &Value) -> i64 {
    r["final"]["state"]
        .as_i64()
        .unwrap_or_else(|| panic!("no final status: {r}"))
}

#[test]
fn rl_planner_completes_a_reach_subgoal_on_sim_node() {
    let d = domain(40);
    let (_sim, _rl) = start(d);
    // From HOME (0.40, 0, 0.35) to a point 0.25 m away over the table.
    let r = run_rclpy(
        SCRIPT,
        &[
            "plan",
            "--task-id",
            "reach-1",
            "--subgoal",
            "move_cart,0.50,-0.15,0.20,0.01",
        ],
        d,
        T,
    );
    assert!(r.get("error").is_none(), "{r}");
    assert_eq!(final_state(&r), SUCCEEDED, "{r}");
    let path = r["final"]["path_length"].as_f64().unwrap();
    assert!(
        path > 0.2 && path < 0.6,
        "TCP path {path} m for a 0.25 m reach: {r}"
    );
    assert!(r["nonzero_commands"].as_i64().unwrap() > 10, "{r}");
    assert_eq!(r["moving_commands_after_end"].as_i64(), Some(0), "{r}");
    assert!(
        r["at_rest"].as_bool().unwrap(),
        "arm still moving after SUCCEEDED: {r}"
    );
    assert!(
        !r["executing"].as_array().unwrap().is_empty(),
        "no EXECUTING status: {r}"
    );
}

#[test]
fn bad_subgoals_fail_cleanly_and_nothing_moves() {
    let d = domain(41);
    let (_sim, _rl) = start(d);
    let cases: [(&str, &[&str], &str); 5] = [
        ("nan", &["move_cart,nan,0.1,0.2"], "not finite"),
        ("unreachable", &["move_cart,0.75,0.5,0.6"], "unreachable"),
        (
            "outside",
            &["move_cart,1.5,0.0,0.2"],
            "outside the workspace",
        ),
        (
            "below-table",
            &["move_cart,0.4,0.0,-0.05"],
            "outside the workspace",
        ),
        (
            "unknown",
            &["move_cart,0.4,0.0,0.2", "fly_to_moon"],
            "unknown action_type",
        ),
    ];
    for (id, subgoals, reason) in cases {
        let mut args = vec!["plan", "--task-id", id];
        for s in subgoals {
            args.extend(["--subgoal", s]);
        }
        let r = run_rclpy(SCRIPT, &args, d, T);
        assert!(r.get("error").is_none(), "{id}: {r}");
        assert_eq!(final_state(&r), FAILED, "{id}: {r}");
        let msg = r["final"]["message"].as_str().unwrap();
        assert!(msg.contains(reason), "{id}: {msg:?} should say {reason:?}");
        assert_eq!(
            r["nonzero_commands"].as_i64(),
            Some(0),
            "{id}: the arm was commanded: {r}"
        );
        let moved = r["joint_change"].as_f64().unwrap();
        assert!(moved < 1e-3, "{id}: joints moved {moved} rad");
    }
}

/// The bug: a plan's motion is previewed when it arrives, in the control loop, and the
/// loop then ticked with the joint state it had read before the preview; a preview longer
/// than `feedback_timeout` (0.2 s) made that state look stale and the task failed at once
/// ("joint states stale for 0.41 s"; 3 of ~140 tasks in a soak with the machine loaded).
/// Here a 64-sub-goal plan (previewed in ~0.4 s on the 2 cores; without the fix the task
/// failed, "stale for 0.41 s") meets a limit of 0.1 s (sim_node publishes every 10 ms),
/// so the test does not need a loaded machine.
#[test]
fn a_plan_whose_motion_preview_outlasts_the_joint_state_limit_still_starts() {
    let d = domain(128);
    let (_sim, _rl) = start_with(d, &["-p", "feedback_timeout:=0.1"]);
    let mut args = vec!["plan", "--task-id", "long-preview", "--timeout", "6"];
    for i in 0..64 {
        args.extend([
            "--subgoal",
            if i % 2 == 0 {
                "move_cart,0.50,-0.20,0.15,0.01"
            } else {
                "move_cart,0.35,0.20,0.35,0.01"
            },
        ]);
    }
    let r = run_rclpy(SCRIPT, &args, d, T);
    assert!(r.get("error").is_none(), "{r}");
    assert!(
        r["final"].is_null() || final_state(&r) == SUCCEEDED,
        "the long plan ended badly within 6 s: {r}"
    );
    assert!(
        r["nonzero_commands"].as_i64().unwrap() > 10,
        "the arm was hardly commanded: {r}"
    );
}
