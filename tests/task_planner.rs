//! task_planner over real DDS: rclpy publishes /instruction as `ros2 topic pub` does, the
//! scene comes from sim_node, and the plan (or the reason there is none) comes back.

mod support;

use std::process::Command;
use std::time::Duration;

use serde_json::Value;
use support::{bin, domain, ros_env, run_rclpy, Proc};

const SCRIPT: &str = "tests/rclpy/planner_client.py";
const T: Duration = Duration::from_secs(60);

fn start(domain: u16, name: &str) -> Proc {
    let mut cmd = Command::new(bin(name));
    cmd.arg("--ros-args");
    if name == "sim_node" {
        // Only the scene is needed here: no need to pace the physics.
        cmd.args(["-p", "real_time:=false", "-p", "scene_rate:=5.0"]);
    }
    ros_env(&mut cmd, domain);
    Proc::spawn(name, cmd)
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
    for (array, instruction) in arrays.iter().zip([en, zh]) {
        assert_eq!(array["instruction"], instruction);
        assert_eq!(array["planner"], "offline");
        assert_eq!(array["frame_id"], "base_link");
        let steps = array["steps"].as_array().unwrap();
        let kinds: Vec<&str> = steps
            .iter()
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
    let steps = arrays[0]["steps"].as_array().unwrap();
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
