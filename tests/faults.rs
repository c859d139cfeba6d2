//! Faults of the running graph on the simulator (issue 8, item 1): a part dies or stalls, the
//! LLM misbehaves, instructions flood in. Each ends with the arm at rest within 200 ms of
//! the fault, seen from outside by an rclpy monitor, and with a /task_status that says what
//! happened.

mod support;

#[path = "../nodes/task_planner/tests/stand_in/mod.rs"]
mod stand_in;

use std::collections::{BTreeMap, BTreeSet};
use std::time::Duration;

use serde_json::json;
use stand_in::{Scripted, StandIn};
use support::graph::{f, node, now, rss_kb, Monitor, EXECUTING, FAILED, PLANNING, SUCCEEDED};
use support::{domain, signal};

/// The arm must be at rest this soon after a fault (s).
const REST_WITHIN: f64 = 0.2;
const TASK: &str = "put the red block in the blue bin";

/// Sends `text` and waits until its task is executing and the arm moves; the task id and
/// the time it was seen moving.
fn start_moving_task(m: &mut Monitor, text: &str) -> (String, f64) {
    wait_for_graph(m);
    let sent = m.instruct(text);
    let id = m.task_for(text, sent - 1.0, Duration::from_secs(30));
    m.wait(Duration::from_secs(30), |e| {
        e["k"] == "s" && e["id"] == id.as_str() && e["state"] == EXECUTING
    })
    .unwrap_or_else(|| panic!("{id} never executed: {:?}", m.statuses(&id)));
    let moving = m
        .wait(Duration::from_secs(10), |e| {
            e["k"] == "j" && f(&e["v"]) > 0.1 && f(&e["t"]) > sent
        })
        .expect("the arm never moved");
    (id, f(&moving["t"]))
}

/// Until the arm reports and discovery has settled (a plan published to an rl_planner whose
/// reader has not matched task_planner's writer yet is lost, as `instruct` knows).
fn wait_for_graph(m: &mut Monitor) {
    m.wait(Duration::from_secs(30), |e| e["k"] == "j")
        .expect("no /joint_states");
    m.record_for(Duration::from_millis(1500));
}

/// The task failed on stale joint states within 1 s of `fault`, and rl_planner sent no
/// motion command after it. When it failed and why.
fn assert_failed_on_stale_joint_states(
    m: &mut Monitor,
    id: &str,
    end: Option<serde_json::Value>,
    fault: f64,
) -> (f64, String) {
    let end = end.unwrap_or_else(|| panic!("{id}: no end after the fault: {:?}", m.statuses(id)));
    assert_eq!(end["state"], FAILED, "{end}");
    let msg = end["msg"].as_str().unwrap().to_string();
    assert!(msg.contains("joint states stale"), "{msg}");
    let failed_at = f(&end["t"]);
    assert!(
        failed_at - fault < 1.0,
        "FAILED {:.2} s after the fault",
        failed_at - fault
    );
    m.record_for(Duration::from_secs(1));
    assert_eq!(
        m.motion_commands_after(failed_at + 0.05),
        0,
        "rl_planner kept commanding an arm it cannot see"
    );
    (failed_at, msg)
}

/// A new sim_node, once it reports, at rest.
fn restart_sim_at_rest(m: &mut Monitor, d: u16) -> support::Proc {
    let restarted = now();
    let sim = node("sim_node", d, &[]);
    m.wait(Duration::from_secs(30), |e| {
        e["k"] == "j" && f(&e["t"]) > restarted
    })
    .expect("the restarted sim_node publishes no joint states");
    m.record_for(Duration::from_millis(500));
    assert!(
        m.max_speed_after(restarted) < support::graph::AT_REST,
        "the restarted arm moved by itself"
    );
    sim
}

fn assert_rest_within(m: &Monitor, fault: f64, until: f64, what: &str) -> f64 {
    let delay = m.rest_delay(fault, until).unwrap_or_else(|| {
        let speeds: Vec<String> = m
            .joints_after(fault)
            .iter()
            .step_by(10)
            .map(|e| format!("{:.2}s:{:.4}", f(&e["t"]) - fault, f(&e["v"])))
            .collect();
        panic!(
            "{what}: the arm was still moving {:.1} s later; joint speed (t: rad/s): {}",
            until - fault,
            speeds.join(" ")
        )
    });
    assert!(
        delay <= REST_WITHIN,
        "{what}: the arm came to rest {:.0} ms after the fault (limit {:.0} ms)",
        delay * 1e3,
        REST_WITHIN * 1e3
    );
    eprintln!("{what}: at rest {:.0} ms after the fault", delay * 1e3);
    delay
}

#[test]
fn killing_rl_planner_mid_motion_stops_the_arm_and_fails_the_task() {
    let d = domain(80);
    let _sim = node("sim_node", d, &[]);
    let mut rl = node("rl_planner", d, &[]);
    let _tp = node("task_planner", d, &["-p", "planner:=offline"]);
    let mut m = Monitor::start(d);
    let (id, _) = start_moving_task(&mut m, TASK);
    let fault = now();
    rl.kill9();
    let end = m
        .final_status(&id, Duration::from_secs(10))
        .unwrap_or_else(|| panic!("{id}: no end after rl_planner died: {:?}", m.statuses(&id)));
    m.record_for(Duration::from_millis(500));
    assert_eq!(end["state"], FAILED, "{end}");
    let msg = end["msg"].as_str().unwrap();
    assert!(msg.contains("stopped reporting"), "{msg}");
    let reported = f(&end["t"]) - fault;
    assert!(reported < 4.0, "FAILED only {reported:.1} s after the kill");
    assert_rest_within(&m, fault, now(), "rl_planner killed");
    eprintln!("rl_planner killed: FAILED {reported:.2} s later: {msg}");
}

/// Found by the soak: task_planner's supervision failed a task whose executor had only
/// frozen for 2.4 s (a loaded machine), and rl_planner, running again, went on moving the
/// arm under a FAILED task. A task ended by anyone must end its motion.
#[test]
fn a_task_failed_elsewhere_stops_the_executor_and_the_arm() {
    let d = domain(86);
    let _sim = node("sim_node", d, &[]);
    let _rl = node("rl_planner", d, &[]);
    let _tp = node("task_planner", d, &["-p", "planner:=offline"]);
    let mut m = Monitor::start(d);
    let (id, _) = start_moving_task(&mut m, TASK);
    let fault = now();
    m.send(json!({"task_status": {"task_id": id, "state": FAILED, "message": "declared lost"}}));
    let end = m
        .wait(Duration::from_secs(5), |e| {
            e["k"] == "s" && e["id"] == id.as_str() && e["state"] == support::graph::CANCELLED
        })
        .unwrap_or_else(|| panic!("{id}: rl_planner did not end it: {:?}", m.statuses(&id)));
    let msg = end["msg"].as_str().unwrap();
    assert!(msg.contains("ended elsewhere: declared lost"), "{msg}");
    m.record_for(Duration::from_secs(1));
    assert_rest_within(&m, fault, now(), "task failed elsewhere");
    assert_eq!(
        m.motion_commands_after(f(&end["t"]) + 0.05),
        0,
        "rl_planner kept commanding a task that had ended"
    );
}

#[test]
fn stopping_task_planner_while_it_plans_fails_the_task_and_nothing_moves() {
    let d = domain(81);
    // An LLM that takes far longer than the test: the kill lands mid-request.
    let llm = StandIn::start(vec![
        Scripted::completion("{\"subgoals\": []}").with_delay(Duration::from_secs(60))
    ]);
    let _sim = node("sim_node", d, &[]);
    let _rl = node("rl_planner", d, &[]);
    let base = format!("llm.base_url:={}", llm.url());
    let mut tp = node(
        "task_planner",
        d,
        &[
            "-p",
            "planner:=llm",
            "-p",
            &base,
            "-p",
            "llm.timeout:=120.0",
        ],
    );
    let mut m = Monitor::start(d);
    let start = now();
    let sent = m.instruct(TASK);
    let id = m.task_for(TASK, sent - 1.0, Duration::from_secs(30));
    assert!(
        wait_until(Duration::from_secs(20), || llm.count() >= 1),
        "the planner never asked the LLM"
    );
    let fault = now();
    let status = tp.terminate(Duration::from_secs(10));
    assert!(
        status.is_some_and(|s| s.success()),
        "task_planner did not stop cleanly on SIGTERM: {status:?}"
    );
    let end = m
        .final_status(&id, Duration::from_secs(5))
        .unwrap_or_else(|| panic!("{id}: left without an end: {:?}", m.statuses(&id)));
    assert_eq!(end["state"], FAILED, "{end}");
    let msg = end["msg"].as_str().unwrap();
    assert!(msg.contains("nothing was executed"), "{msg}");
    m.record_for(Duration::from_millis(500));
    assert_eq!(m.of_kind("g").count(), 0, "a plan was published");
    assert_eq!(m.motion_commands_after(start), 0, "the arm was commanded");
    assert!(m.max_speed_after(start) < support::graph::AT_REST);
    eprintln!(
        "task_planner stopped: FAILED {:.2} s later: {msg}",
        f(&end["t"]) - fault
    );
}

#[test]
fn a_sim_node_restart_fails_the_running_task_cleanly_and_the_next_task_succeeds() {
    let d = domain(82);
    let mut sim = node("sim_node", d, &[]);
    let _rl = node("rl_planner", d, &[]);
    let _tp = node("task_planner", d, &["-p", "planner:=offline"]);
    let mut m = Monitor::start(d);
    let (id, _) = start_moving_task(&mut m, TASK);
    let fault = now();
    sim.kill9();
    let end = m.final_status(&id, Duration::from_secs(5));
    let (failed_at, msg) = assert_failed_on_stale_joint_states(&mut m, &id, end, fault);
    let _sim2 = restart_sim_at_rest(&mut m, d);
    let text = "put the green block in the red bin";
    let sent = m.instruct(text);
    let id2 = m.task_for(text, sent - 1.0, Duration::from_secs(30));
    let end2 = m
        .final_status(&id2, Duration::from_secs(90))
        .expect("the task after the restart never ended");
    assert_eq!(end2["state"], SUCCEEDED, "after the restart: {end2}");
    eprintln!(
        "sim_node killed: FAILED {:.2} s later ({msg}); the next task succeeded",
        failed_at - fault
    );
}

#[test]
fn a_stall_of_joint_states_stops_the_task_and_the_arm() {
    let d = domain(83);
    let mut sim = node("sim_node", d, &[]);
    let _rl = node("rl_planner", d, &[]);
    let _tp = node("task_planner", d, &["-p", "planner:=offline"]);
    let mut m = Monitor::start(d);
    let (id, _) = start_moving_task(&mut m, TASK);
    // A frozen sim_node (SIGSTOP): /joint_states stop, the process stays.
    let pid = sim.child.id();
    let stalled = now();
    signal(pid, "STOP");
    let end = m.final_status(&id, Duration::from_secs(3));
    std::thread::sleep(Duration::from_secs_f64(
        (stalled + 1.0 - now()).clamp(0.0, 1.0),
    ));
    let resumed = now();
    signal(pid, "CONT");
    let (failed_at, msg) = assert_failed_on_stale_joint_states(&mut m, &id, end, stalled);
    // Regression: rustdds 0.15.1 ended its threads when poll() saw EINTR, as it does after
    // SIGCONT, and the node exited (runtime's dds_health) to be restarted. The patched
    // rustdds waits again: sim_node carries on, and the arm is at rest at once.
    assert!(
        sim.child.try_wait().unwrap().is_none(),
        "sim_node ended after SIGSTOP and SIGCONT"
    );
    assert_rest_within(&m, resumed, now(), "joint states stalled, then resumed");
    eprintln!(
        "stall: FAILED {:.2} s into it ({msg}); sim_node carried on",
        failed_at - stalled
    );
}

/// What the task_planner with an LLM says when the LLM is down, slow or talks nonsense.
#[test]
fn an_llm_that_is_down_slow_or_talks_nonsense_fails_the_task_and_nothing_moves() {
    let d = domain(84);
    let _sim = node("sim_node", d, &[]);
    let _rl = node("rl_planner", d, &[]);
    let mut m = Monitor::start(d);
    let start = now();
    let closed_port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let slow = StandIn::start(vec![
        Scripted::completion("{\"subgoals\": []}").with_delay(Duration::from_secs(20))
    ]);
    let garbage = StandIn::start(vec![Scripted::completion(
        "Sure! I'd love to help you move blocks \u{1F916} ... {{{ not json",
    )]);
    let cases = [
        (
            "down",
            format!("http://127.0.0.1:{closed_port}"),
            "cannot reach",
        ),
        ("slow", slow.url(), "timed out"),
        ("garbage", garbage.url(), "JSON"),
    ];
    for (what, url, expect) in cases {
        let base = format!("llm.base_url:={url}");
        let _tp = node(
            "task_planner",
            d,
            &[
                "-p",
                "planner:=llm",
                "-p",
                &base,
                "-p",
                "llm.timeout:=1.0",
                "-p",
                "llm.max_retries:=1",
                "-p",
                "llm.max_repairs:=1",
            ],
        );
        let text = format!("{TASK} ({what})");
        // The node may still be discovering: resend until it answers.
        let mut id = None;
        for _ in 0..10 {
            let sent = m.instruct(&text);
            if let Some(e) = m.wait(Duration::from_secs(3), |e| {
                e["k"] == "s"
                    && e["state"] == PLANNING
                    && f(&e["t"]) >= sent - 0.5
                    && e["msg"].as_str().is_some_and(|s| s.contains(&text))
            }) {
                id = Some(e["id"].as_str().unwrap().to_string());
                break;
            }
        }
        let id = id.unwrap_or_else(|| panic!("{what}: task_planner never answered"));
        let end = m
            .final_status(&id, Duration::from_secs(30))
            .unwrap_or_else(|| panic!("{what}: no end: {:?}", m.statuses(&id)));
        assert_eq!(end["state"], FAILED, "{what}: {end}");
        let msg = end["msg"].as_str().unwrap();
        assert!(
            msg.contains(expect),
            "{what}: {msg:?} should say {expect:?}"
        );
        eprintln!("LLM {what}: {msg}");
    }
    m.record_for(Duration::from_millis(300));
    assert_eq!(m.of_kind("g").count(), 0, "a plan was published");
    assert_eq!(m.motion_commands_after(start), 0, "the arm was commanded");
    assert!(m.max_speed_after(start) < support::graph::AT_REST);
}

/// Tasks answered among `texts` sent after `since`: id → final state (or PLANNING only).
fn answers(m: &Monitor, texts: &BTreeSet<String>, since: f64) -> BTreeMap<String, (String, i64)> {
    let mut by_id: BTreeMap<String, (String, i64)> = BTreeMap::new();
    for e in m.of_kind("s").filter(|e| f(&e["t"]) >= since) {
        let id = e["id"].as_str().unwrap().to_string();
        let state = e["state"].as_i64().unwrap();
        if state == PLANNING {
            let msg = e["msg"].as_str().unwrap_or("");
            if let Some(t) = msg.strip_prefix("planning: ") {
                if texts.contains(t) {
                    by_id.entry(id).or_insert((t.to_string(), PLANNING));
                }
            }
        } else if let Some(entry) = by_id.get_mut(&id) {
            if state >= SUCCEEDED {
                entry.1 = state;
            }
        }
    }
    by_id
}

fn flood(m: &mut Monitor, tag: &str, n: usize) -> (BTreeMap<String, (String, i64)>, Vec<String>) {
    let texts: Vec<String> = (0..n).map(|i| format!("sing me song {tag}-{i}")).collect();
    let set: BTreeSet<String> = texts.iter().cloned().collect();
    let since = now() - 0.5;
    m.send(json!({ "flood": texts, "rate": 200.0 }));
    let mut got = BTreeMap::new();
    for _ in 0..600 {
        m.record_for(Duration::from_millis(100));
        got = answers(m, &set, since);
        if got.len() == n && got.values().all(|(_, s)| *s != PLANNING) {
            break;
        }
    }
    let busy: Vec<String> = m
        .of_kind("s")
        .filter(|e| f(&e["t"]) >= since && e["state"] == FAILED)
        .filter_map(|e| e["msg"].as_str())
        .filter(|s| s.contains("planner busy"))
        .map(String::from)
        .collect();
    (got, busy)
}

#[test]
fn a_flood_of_instructions_is_answered_one_by_one_with_bounded_queue_and_memory() {
    let d = domain(85);
    // Each instruction takes the LLM 20 ms: 200 a second overflow the queue of 8.
    let llm = StandIn::start(vec![
        Scripted::completion("no plan today").with_delay(Duration::from_millis(20))
    ]);
    let _sim = node("sim_node", d, &["-p", "real_time:=false"]);
    let base = format!("llm.base_url:={}", llm.url());
    let tp = node(
        "task_planner",
        d,
        &[
            "-p",
            "planner:=llm",
            "-p",
            &base,
            "-p",
            "llm.max_retries:=0",
            "-p",
            "llm.max_repairs:=0",
        ],
    );
    let mut m = Monitor::start(d);
    // Until the node answers (discovery), then a warm-up flood.
    for _ in 0..20 {
        let sent = m.instruct("sing me a warm-up song");
        if m.wait(Duration::from_secs(2), |e| {
            e["k"] == "s" && f(&e["t"]) >= sent - 0.5 && e["state"] == FAILED
        })
        .is_some()
        {
            break;
        }
    }
    let (warm, _) = flood(&mut m, "warm", 200);
    assert_eq!(warm.len(), 200, "warm-up: {} of 200 answered", warm.len());
    let rss_before = rss_kb(tp.child.id());
    let n = 1000;
    let (got, busy) = flood(&mut m, "flood", n);
    let rss_after = rss_kb(tp.child.id());
    let unanswered = got.values().filter(|(_, s)| *s == PLANNING).count();
    assert_eq!(got.len(), n, "{} of {n} instructions got a task", got.len());
    assert_eq!(unanswered, 0, "{unanswered} tasks never ended");
    assert!(got.values().all(|(_, s)| *s == FAILED), "{got:?}");
    assert!(
        !busy.is_empty(),
        "no instruction was refused: the queue is not bounded"
    );
    let growth_kb = rss_after as i64 - rss_before as i64;
    eprintln!(
        "flood: {n} instructions answered, {} refused as busy, {} asked the LLM; task_planner RSS {} → {} kB ({growth_kb:+} kB)",
        busy.len(),
        llm.count(),
        rss_before,
        rss_after
    );
    assert!(
        growth_kb < 8 * 1024,
        "task_planner grew by {growth_kb} kB over {n} instructions"
    );
}

fn wait_until(timeout: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let end = std::time::Instant::now() + timeout;
    while std::time::Instant::now() < end {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    cond()
}
