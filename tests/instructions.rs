//! An instruction as `ros2 topic pub /instruction ...` sends it: repeated every second
//! until Ctrl-C. The copies are the same request as the task already running, not new
//! tasks that pre-empt it (before: 24 tasks in 25 s, and the arm never got past sub-goal
//! 2); and once the block is in the bin, the instruction succeeds at once, without motion.

mod support;

use std::time::{Duration, Instant};

use support::domain;
use support::graph::{node, now, Monitor, CANCELLED, PLANNING, SUCCEEDED};

const TEXT: &str = "put the red block in the blue bin";

#[test]
fn an_instruction_repeated_every_second_is_one_task_and_then_already_done() {
    let d = domain(114);
    let _sim = node("sim_node", d, &[]);
    let _executor = node("rl_planner", d, &[]);
    let _planner = node("task_planner", d, &["-p", "planner:=offline"]);
    let mut mon = Monitor::start(d);
    mon.wait(Duration::from_secs(60), |e| e["k"] == "j")
        .expect("no /joint_states");
    std::thread::sleep(Duration::from_millis(1500));

    let start = now();
    let task = {
        mon.instruct(TEXT);
        mon.task_for(TEXT, start, Duration::from_secs(20))
    };
    // As `ros2 topic pub` at 1 Hz, until the task ends.
    let end = Instant::now() + Duration::from_secs(90);
    let done = loop {
        if let Some(s) = mon.wait(Duration::from_secs(1), |e| {
            e["k"] == "s" && e["id"] == task && e["state"].as_i64().unwrap_or(0) >= SUCCEEDED
        }) {
            break s;
        }
        assert!(Instant::now() < end, "the task did not end");
        mon.instruct(TEXT);
    };
    let repeats_sent = mon.of_kind("sent").count();
    assert!(repeats_sent >= 5, "only {repeats_sent} copies were sent");
    assert_eq!(done["state"], SUCCEEDED, "{done}");
    let tasks: std::collections::BTreeSet<&str> = mon
        .of_kind("s")
        .filter(|e| e["state"] == PLANNING && e["msg"].as_str().is_some_and(|m| m.contains(TEXT)))
        .filter_map(|e| e["id"].as_str())
        .collect();
    assert_eq!(tasks.len(), 1, "{repeats_sent} copies made tasks {tasks:?}");
    assert!(
        !mon.of_kind("s").any(|e| e["state"] == CANCELLED),
        "a copy pre-empted the task"
    );

    // Now the red block is in the blue bin: the same instruction has nothing to do.
    std::thread::sleep(Duration::from_secs(2));
    let again = now();
    mon.instruct(TEXT);
    let second = mon.task_for(TEXT, again, Duration::from_secs(20));
    assert_ne!(second, task);
    let end = mon
        .final_status(&second, Duration::from_secs(15))
        .expect("the repeat did not end");
    assert_eq!(end["state"], SUCCEEDED, "{end}");
    let message = end["msg"].as_str().unwrap();
    assert!(
        message.contains("nothing to do") && message.contains("blue bin"),
        "{message}"
    );
    mon.record_for(Duration::from_secs(2));
    assert_eq!(
        mon.motion_commands_after(again),
        0,
        "the arm was commanded for a goal that held"
    );
}
