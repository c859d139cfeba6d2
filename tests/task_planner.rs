//! task_planner over real DDS: rclpy publishes /instruction as `ros2 topic pub` does, the
//! scene comes from sim_node, and the plan (or the reason there is none) comes back. With the
//! LLM planner, the LLM is a local OpenAI-compatible stand-in server (real HTTP over loopback
//! TCP, on a thread of this test process) and the API key is a sentinel that must appear in
//! none of the node's output.

#[path = "../nodes/task_planner/tests/stand_in/mod.rs"]
mod stand_in;
mod support;

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use serde_json::{json, Value};
use stand_in::{Scripted, StandIn};
use support::{bin, domain, repo, ros_env, run_rclpy, Proc};

const SCRIPT: &str = "tests/rclpy/planner_client.py";
const T: Duration = Duration::from_secs(60);
/// The API key the LLM tests give the node: it must reach the stand-in's Authorization header
/// and nothing else.
const SENTINEL_KEY: &str = "sk-sentinel-3b7f0c1e-NEVER-LOG-ME-9d2a";

fn start(domain: u16, name: &str) -> Proc {
    let mut cmd = Command::new(bin(name));
    cmd.arg("--ros-args");
    if name == "sim_node" {
        // Only the scene is needed here: no need to pace the physics.
        cmd.args(["-p", "real_time:=false", "-p", "scene_rate:=5.0"]);
    }
    // planner=auto (the default) must pick the offline planner whatever the developer's shell holds.
    cmd.env_remove("DEEPSEEK_API_KEY");
    ros_env(&mut cmd, domain);
    Proc::spawn(name, cmd)
}

/// task_planner with params/task_planner.yaml, `params` on top, DEEPSEEK_API_KEY set to the
/// sentinel, debug logging, and its stdout and stderr both written to the returned file (the
/// shell execs the node, so the Proc's PID is the node's and it is stopped by that PID).
fn start_planner_with_key(domain: u16, params: &[String], tag: &str) -> (Proc, PathBuf) {
    let log = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "task_planner_{tag}_{}_{domain}.log",
        std::process::id()
    ));
    let _ = std::fs::remove_file(&log);
    let mut cmd = Command::new("bash");
    cmd.arg("-c")
        .arg(r#"exec "$0" "$@" >"$TASK_PLANNER_LOG" 2>&1"#)
        .arg(bin("task_planner"))
        .arg("--ros-args")
        .arg("--params-file")
        .arg(repo().join("params/task_planner.yaml"))
        .args(["--log-level", "debug"]);
    for p in params {
        cmd.args(["-p", p]);
    }
    cmd.env("TASK_PLANNER_LOG", &log)
        .env("DEEPSEEK_API_KEY", SENTINEL_KEY)
        // --log-level decides (RUST_LOG would win over it).
        .env_remove("RUST_LOG");
    ros_env(&mut cmd, domain);
    (Proc::spawn("task_planner", cmd), log)
}

/// Everything the node wrote, after it has been stopped; asserts the key is not in it, nor
/// in what it logged on /rosout, and that both really hold the node's logs (so the check
/// cannot pass on empty output).
fn assert_key_never_logged(mut planner: Proc, log: &PathBuf, r: &Value) -> String {
    planner.terminate(Duration::from_secs(5));
    let text = std::fs::read_to_string(log).unwrap_or_default();
    // The text goes into every failure message below; the file is not needed any more.
    let _ = std::fs::remove_file(log);
    assert!(
        text.contains("using the llm planner"),
        "the node's log is not what was expected:\n{text}"
    );
    assert!(
        !text.contains(SENTINEL_KEY),
        "the API key leaked into:\n{text}"
    );
    assert!(
        !text.contains("NEVER-LOG-ME"),
        "part of the API key leaked into:\n{text}"
    );
    let rosout = support::strings(&r["rosout"]);
    assert!(!rosout.is_empty(), "nothing received on /rosout: {r}");
    for line in &rosout {
        assert!(
            !line.contains("NEVER-LOG-ME"),
            "the API key leaked on /rosout: {line}"
        );
    }
    text
}

/// "put the red block in the blue bin" for the default scene (assets/scenes/default.yaml:
/// red_block at (0.45, -0.15), blue_bin at (0.28, 0.38), 8 cm tall), written out as an LLM
/// would answer it: above, grasp, close, lift, over the bin, lower, open, retreat, home.
/// `grasp_z` lets a test make it unsafe.
fn red_to_blue_bin_reply(grasp_z: f64) -> String {
    let cart = |what: &str, x: f64, y: f64, z: f64| {
        json!({"action_type": "move_cart", "target_description": what,
               "parameters": {"x": x, "y": y, "z": z}})
    };
    let gripper = |action: &str, what: &str| json!({"action_type": action, "target_description": what, "parameters": {}});
    json!({"subgoals": [
        cart("above the red block", 0.45, -0.15, 0.20),
        cart("grasp the red block", 0.45, -0.15, grasp_z),
        gripper("close_gripper", "red block"),
        cart("lift the red block", 0.45, -0.15, 0.20),
        cart("above the blue bin", 0.28, 0.38, 0.20),
        cart("lower the red block into the blue bin", 0.28, 0.38, 0.12),
        gripper("open_gripper", "release the red block in the blue bin"),
        cart("retreat above the blue bin", 0.28, 0.38, 0.20),
        gripper("move_home", "home"),
    ]})
    .to_string()
}

fn llm_params(server_url: &str, extra: &[&str]) -> Vec<String> {
    let mut p = vec![
        "planner:=llm".to_string(),
        format!("llm.base_url:={server_url}"),
        "llm.timeout:=5.0".into(),
        "llm.max_retries:=0".into(),
    ];
    p.extend(extra.iter().map(|s| s.to_string()));
    p
}

fn states<'a>(r: &'a Value, task_id: &str) -> Vec<&'a Value> {
    r["statuses"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["task_id"] == task_id)
        .collect()
}

#[test]
fn an_english_and_a_chinese_instruction_become_validated_subgoal_arrays() {
    let d = domain(30);
    let _sim = start(d, "sim_node");
    let _planner = start(d, "task_planner");
    let en = "pick up the red block and put it in the blue bin";
    let zh = "把绿色方块放到红色箱子里";
    let r = run_rclpy(SCRIPT, &[en, zh], d, T);
    assert!(r.get("error").is_none(), "{r}");
    let arrays = r["subgoals"].as_array().unwrap();
    assert_eq!(arrays.len(), 2, "{r}");
    // Nothing executes here, so each plan was sent again; every copy the same plan.
    assert!(r["differing_copies"].as_array().unwrap().is_empty(), "{r}");
    for array in arrays {
        let n = r["copies"][array["task_id"].as_str().unwrap()]
            .as_i64()
            .unwrap();
        assert!(n >= 2, "{n} copies of {}: {r}", array["task_id"]);
    }
    for (array, instruction) in arrays.iter().zip([en, zh]) {
        assert_eq!(array["instruction"], instruction);
        assert_eq!(array["planner"], "offline");
        assert_eq!(array["frame_id"], "base_link");
        let steps = array["steps"].as_array().unwrap();
        // The pick and place, without the waypoints a crossing passes over objects.
        let kinds: Vec<&str> = steps
            .iter()
            .filter(|s| !s["target"].as_str().unwrap().starts_with("over "))
            .map(|s| s["action_type"].as_str().unwrap())
            .collect();
        assert_eq!(
            kinds,
            [
                "move_cart",
                "move_cart",
                "close_gripper",
                "move_cart",
                "move_cart",
                "move_cart",
                "open_gripper",
                "move_cart",
                "move_home"
            ],
            "{array}"
        );
        let task = array["task_id"].as_str().unwrap();
        let s = states(&r, task);
        assert_eq!(s.first().unwrap()["state"], 0, "PLANNING first: {s:?}");
        assert!(
            s.iter().all(|x| x["state"] != 3),
            "no FAILED for a good plan: {s:?}"
        );
        assert_eq!(s.last().unwrap()["total"], steps.len());
    }
    // The grasp is at the red block of the default scene (0.45, -0.15), the release over the blue bin.
    let steps: Vec<&Value> = arrays[0]["steps"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| !s["target"].as_str().unwrap().starts_with("over "))
        .collect();
    let grasp = &steps[1]["position"];
    assert!(
        (grasp[0].as_f64().unwrap() - 0.45).abs() < 0.01
            && (grasp[1].as_f64().unwrap() + 0.15).abs() < 0.01,
        "{grasp}"
    );
    let release = &steps[5]["position"];
    assert!(
        (release[0].as_f64().unwrap() - 0.28).abs() < 0.05
            && (release[1].as_f64().unwrap() - 0.38).abs() < 0.05,
        "{release}"
    );
    assert_ne!(arrays[0]["task_id"], arrays[1]["task_id"]);
}

#[test]
fn instructions_that_cannot_be_planned_fail_with_a_reason_and_publish_nothing() {
    let d = domain(31);
    let _sim = start(d, "sim_node");
    let _planner = start(d, "task_planner");
    let long = "put the red block in the blue bin ".repeat(40);
    let cases = [
        "",
        "put the purple block in the blue bin",
        "sing me a song",
        "把红色方块放到紫色箱子里",
        long.as_str(),
    ];
    let r = run_rclpy(SCRIPT, &cases, d, T);
    assert!(r.get("error").is_none(), "{r}");
    assert!(
        r["subgoals"].as_array().unwrap().is_empty(),
        "an invalid instruction produced sub-goals: {r}"
    );
    let failed: Vec<&Value> = r["statuses"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["state"] == 3)
        .collect();
    assert_eq!(failed.len(), cases.len(), "{r}");
    let messages: Vec<&str> = failed
        .iter()
        .map(|s| s["message"].as_str().unwrap())
        .collect();
    assert!(
        messages.iter().any(|m| m.contains("purple")),
        "{messages:?}"
    );
    assert!(
        messages.iter().any(|m| m.contains("at most")),
        "{messages:?}"
    );
    assert!(messages.iter().all(|m| !m.is_empty()));
}

#[test]
fn the_llm_planner_plans_through_the_stand_in_and_the_subgoal_array_says_llm() {
    let d = domain(32);
    let server = StandIn::start(vec![Scripted::completion(&red_to_blue_bin_reply(0.02))]);
    let _sim = start(d, "sim_node");
    let (planner, log) = start_planner_with_key(d, &llm_params(&server.url(), &[]), "llm_ok");
    let instruction = "pick up the red block and put it in the blue bin";
    let r = run_rclpy(SCRIPT, &["--rosout", instruction], d, T);
    let text = assert_key_never_logged(planner, &log, &r);
    assert!(r.get("error").is_none(), "{r}\n{text}");

    let arrays = r["subgoals"].as_array().unwrap();
    assert_eq!(arrays.len(), 1, "{r}\n{text}");
    let array = &arrays[0];
    assert_eq!(array["planner"], "llm", "{array}");
    assert_eq!(array["instruction"], instruction);
    let steps = array["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 9, "{array}");
    // Exactly what the stand-in answered: the grasp point and the release point.
    assert_eq!(steps[1]["position"], json!([0.45, -0.15, 0.02]), "{array}");
    assert_eq!(steps[5]["position"], json!([0.28, 0.38, 0.12]), "{array}");
    let s = states(&r, array["task_id"].as_str().unwrap());
    assert!(s.iter().all(|x| x["state"] != 3), "no FAILED: {s:?}");
    let last = s.last().unwrap();
    assert_eq!(last["total"], 9);
    assert!(
        last["message"].as_str().unwrap().contains("llm planner"),
        "{last}"
    );

    // One request, with the key as a bearer token and the scene from sim_node in the prompt.
    let reqs = server.requests();
    assert_eq!(reqs.len(), 1, "{reqs:?}");
    let req = &reqs[0];
    assert_eq!(req.path, "/chat/completions");
    assert_eq!(
        req.header("authorization"),
        Some(format!("Bearer {SENTINEL_KEY}").as_str())
    );
    assert_eq!(req.json()["model"], "deepseek-chat");
    let messages = req.messages();
    let user = messages.last().unwrap()["content"].as_str().unwrap();
    for needle in ["red_block", "blue_bin", instruction] {
        assert!(user.contains(needle), "{needle} not in the prompt: {user}");
    }
}

#[test]
fn an_llm_plan_still_unsafe_after_the_repairs_fails_and_publishes_nothing() {
    let d = domain(33);
    // Every answer grasps 5 cm inside the table.
    let server = StandIn::start(vec![Scripted::completion(&red_to_blue_bin_reply(-0.05))]);
    let _sim = start(d, "sim_node");
    let params = llm_params(&server.url(), &["llm.max_repairs:=1"]);
    let (planner, log) = start_planner_with_key(d, &params, "llm_unsafe");
    let r = run_rclpy(
        SCRIPT,
        &["--rosout", "put the red block in the blue bin"],
        d,
        T,
    );
    let text = assert_key_never_logged(planner, &log, &r);
    assert!(r.get("error").is_none(), "{r}\n{text}");
    assert!(
        r["subgoals"].as_array().unwrap().is_empty(),
        "an unsafe plan was published: {r}"
    );
    let failed: Vec<&Value> = r["statuses"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["state"] == 3)
        .collect();
    assert_eq!(failed.len(), 1, "{r}");
    let reason = failed[0]["message"].as_str().unwrap();
    assert!(reason.contains("below the minimum z"), "{reason}");
    assert!(reason.contains("after 2 attempt(s)"), "{reason}");
    assert!(reason.contains("steps[1]"), "{reason}");

    // The first answer and one repair round (llm.max_repairs = 1), the errors fed back.
    let reqs = server.requests();
    assert_eq!(reqs.len(), 2, "{reqs:?}");
    let repair = reqs[1].messages();
    let last = repair.last().unwrap()["content"].as_str().unwrap();
    assert!(last.contains("below the minimum z"), "{last}");
}

#[test]
fn auto_with_a_key_and_an_unreachable_llm_falls_back_only_when_asked() {
    // A port nothing listens on: connection refused at once.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("http://127.0.0.1:{port}");
    let instruction = "put the red block in the blue bin";
    for (offset, fallback) in [(34, true), (35, false)] {
        let d = domain(offset);
        let _sim = start(d, "sim_node");
        let params = [
            "planner:=auto".to_string(),
            format!("llm.base_url:={url}"),
            "llm.max_retries:=0".into(),
            format!("llm.fallback_offline:={fallback}"),
        ];
        let (planner, log) = start_planner_with_key(d, &params, "fallback");
        let r = run_rclpy(SCRIPT, &["--rosout", instruction], d, T);
        let text = assert_key_never_logged(planner, &log, &r);
        assert!(r.get("error").is_none(), "{r}\n{text}");
        let arrays = r["subgoals"].as_array().unwrap();
        let statuses = r["statuses"].as_array().unwrap();
        if fallback {
            assert_eq!(arrays.len(), 1, "{r}\n{text}");
            // The offline planner made it, and the SubgoalArray says so.
            assert_eq!(arrays[0]["planner"], "offline", "{r}");
            let last = statuses.last().unwrap()["message"].as_str().unwrap();
            assert!(last.contains("fallback"), "{last}");
            assert!(text.contains("llm.fallback_offline is true"), "{text}");
        } else {
            assert!(arrays.is_empty(), "{r}");
            let failed: Vec<&Value> = statuses.iter().filter(|s| s["state"] == 3).collect();
            assert_eq!(failed.len(), 1, "{r}");
            let reason = failed[0]["message"].as_str().unwrap();
            assert!(reason.contains("cannot reach the LLM server"), "{reason}");
        }
    }
}
