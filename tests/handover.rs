//! Handing a plan from task_planner to rl_planner over /subgoals, when the hand-over is not
//! clean: the plan is lost (in a fresh-clone CI run a secured writer counted rl_planner as
//! matched and then could not encrypt for it: "Could not find a remote EndpointCryptoHandle",
//! and the task failed unexecuted), or the same plan arrives more than once (task_planner's
//! re-sends, `ros2 topic pub` at 1 Hz). Watched from outside by the rclpy monitor.

mod support;

use std::time::Duration;

use serde_json::json;
use support::domain;
use support::graph::{f, node, now, Monitor, CANCELLED, EXECUTING, FAILED, SUCCEEDED};

const TASK: &str = "put the red block in the blue bin";

#[test]
fn a_plan_no_executor_acknowledges_is_sent_again_then_fails_saying_how_often() {
    let d = domain(100);
    let _sim = node("sim_node", d, &[]);
    // No rl_planner: the monitor's /subgoals reader is the "executor" that never answers.
    let _tp = node("task_planner", d, &["-p", "planner:=offline"]);
    let mut m = Monitor::start(d);
    m.wait(Duration::from_secs(30), |e| e["k"] == "j")
        .expect("no /joint_states");
    m.record_for(Duration::from_millis(1500));
    let sent = m.instruct(TASK);
    let id = m.task_for(TASK, sent - 1.0, Duration::from_secs(30));
    let end = m
        .final_status(&id, Duration::from_secs(30))
        .unwrap_or_else(|| panic!("{id} never ended: {:?}", m.statuses(&id)));
    m.record_for(Duration::from_millis(1000));

    assert_eq!(end["state"], FAILED, "{end}");
    let msg = end["msg"].as_str().unwrap();
    assert!(msg.contains("never acknowledged"), "{msg}");
    let sends: usize = msg
        .split("(sent ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("the reason does not say how often it was sent: {msg}"));
    let copies: Vec<f64> = m
        .of_kind("g")
        .filter(|g| g["id"] == id.as_str())
        .map(|g| f(&g["t"]))
        .collect();
    eprintln!("{id}: {} copies seen at {copies:?}; {msg}", copies.len());
    // 2.0 s without an answer at one copy per 0.5 s (params/task_planner.yaml).
    assert!(sends >= 3, "only {sends} sends in 2 s: {msg}");
    assert_eq!(
        copies.len(),
        sends,
        "copies seen on /subgoals vs the reason"
    );
    for gap in copies.windows(2).map(|w| w[1] - w[0]) {
        assert!(
            (0.3..1.5).contains(&gap),
            "copies {gap:.2} s apart: {copies:?}"
        );
    }
    assert!(
        f(&end["t"]) > copies[copies.len() - 1],
        "a copy was sent after the task failed: {copies:?}, failed at {}",
        end["t"]
    );
    assert_eq!(m.motion_commands_after(sent), 0);
}

#[test]
fn a_plan_received_three_times_runs_once() {
    // Before: each copy pre-empted the running task ("pre-empted by task twice") and
    // started it again from its first sub-goal.
    let d = domain(101);
    let _sim = node("sim_node", d, &[]);
    let _rl = node("rl_planner", d, &[]);
    let mut m = Monitor::start(d);
    m.wait(Duration::from_secs(30), |e| e["k"] == "j")
        .expect("no /joint_states");
    m.record_for(Duration::from_millis(1500));
    let id = "thrice";
    let plan = json!({"subgoals": {"task_id": id, "subgoals": [
        ["move_cart", 0.5, -0.15, 0.2, 0.01, 0.5],
        ["move_cart", 0.45, 0.1, 0.25, 0.01, 0.5],
    ]}});
    m.send(plan.clone());
    m.wait(Duration::from_secs(30), |e| {
        e["k"] == "s" && e["id"] == id && e["state"] == EXECUTING
    })
    .unwrap_or_else(|| panic!("{id} never executed: {:?}", m.statuses(id)));
    m.record_for(Duration::from_millis(300));
    m.send(plan.clone());
    let end = m
        .final_status(id, Duration::from_secs(60))
        .unwrap_or_else(|| panic!("{id} never ended: {:?}", m.statuses(id)));
    assert_eq!(end["state"], SUCCEEDED, "{end}: {:?}", m.statuses(id));
    let ended = now();
    m.send(plan);
    m.record_for(Duration::from_millis(1500));

    let ends: Vec<_> = m
        .statuses(id)
        .into_iter()
        .filter(|s| s["state"].as_i64().unwrap_or(0) >= SUCCEEDED)
        .collect();
    assert_eq!(ends.len(), 1, "one task, one end: {ends:?}");
    assert!(
        !m.statuses(id).iter().any(|s| s["state"] == CANCELLED),
        "{:?}",
        m.statuses(id)
    );
    let restarts = m
        .statuses(id)
        .iter()
        .filter(|s| {
            s["msg"]
                .as_str()
                .is_some_and(|t| t.starts_with("sub-goal 1/2"))
        })
        .filter(|s| s["state"] == EXECUTING && !s["msg"].as_str().unwrap().contains("progress"))
        .count();
    assert_eq!(restarts, 1, "started more than once: {:?}", m.statuses(id));
    assert_eq!(
        m.motion_commands_after(ended + 0.1),
        0,
        "the copy after the end moved the arm"
    );
}
