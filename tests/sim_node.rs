//! sim_node over real DDS, driven by rclpy like any ROS 2 client would.

mod support;

use std::process::Command;
use std::time::Duration;

use serde_json::Value;
use support::{bin, domain, ros_env, run_rclpy, strings, Proc};

const SCRIPT: &str = "tests/rclpy/sim_client.py";
const T: Duration = Duration::from_secs(60);

fn start_sim(domain: u16, args: &[&str]) -> Proc {
    let mut cmd = Command::new(bin("sim_node"));
    cmd.arg("--ros-args").args(args);
    ros_env(&mut cmd, domain);
    Proc::spawn("sim_node", cmd)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn rclpy_joint_velocity_moves_the_arm_and_the_watchdog_stops_it() {
    let d = domain(20);
    let _sim = start_sim(d, &["--params-file", "params/sim_node.yaml"]);
    let r = run_rclpy(
        SCRIPT,
        &[
            "drive",
            "--joint",
            "joint1",
            "--velocity",
            "0.5",
            "--seconds",
            "1.0",
        ],
        d,
        T,
    );
    assert!(r.get("error").is_none(), "{r}");
    let names: Vec<&str> = strings(&r["names"]);
    assert_eq!(
        &names[..6],
        ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"]
    );
    assert!(
        names.len() > 6,
        "the gripper joint is published too: {names:?}"
    );
    let moved = f(&r["after"]["joint1"]) - f(&r["before"]["joint1"]);
    let expect = 0.5 * f(&r["drive_seconds"]);
    assert!(
        (moved - expect).abs() < 0.1,
        "joint1 moved {moved} rad, commanded {expect}"
    );
    assert!(
        (f(&r["moving_velocity"]["joint1"]) - 0.5).abs() < 0.05,
        "{r}"
    );
    for j in ["joint2", "joint3", "joint4", "joint5", "joint6"] {
        let dq = f(&r["after"][j]) - f(&r["before"][j]);
        assert!(dq.abs() < 0.01, "{j} drifted {dq} rad");
    }
    // Watchdog (100 ms) plus the motors' stop: at rest well within 0.3 s of the last command.
    let rest = f(&r["rest_after_stop_s"]);
    assert!(
        rest < 0.3,
        "arm still moving {rest} s after commands stopped"
    );
    assert!(f(&r["after_velocity"]["joint1"]).abs() < 1e-3);
    let rate = f(&r["state_rate_hz"]);
    assert!(rate > 80.0, "/joint_states at {rate} Hz");
}

#[test]
fn bad_joint_velocity_commands_never_move_the_arm() {
    let d = domain(21);
    let _sim = start_sim(d, &[]);
    let r = run_rclpy(SCRIPT, &["bad-commands"], d, T);
    assert!(r.get("error").is_none(), "{r}");
    assert!(
        f(&r["max_speed"]) < 1e-3,
        "a refused command moved the arm: {r}"
    );
    assert!(f(&r["max_displacement"]) < 1e-3, "{r}");
}

#[test]
fn late_subscribers_get_the_scene_and_the_robot_description() {
    let d = domain(22);
    let _sim = start_sim(d, &[]);
    std::thread::sleep(Duration::from_secs(2));
    let r = run_rclpy(SCRIPT, &["latched"], d, T);
    assert!(r.get("error").is_none(), "{r}");
    assert_eq!(r["urdf_has_joints"], true);
    assert_eq!(r["frame_id"], "base_link");
    let objects = r["objects"].as_array().unwrap();
    let kinds: Vec<&str> = objects
        .iter()
        .map(|o| o["kind"].as_str().unwrap())
        .collect();
    assert!(
        kinds.contains(&"block") && kinds.contains(&"bin") && kinds.contains(&"table"),
        "{kinds:?}"
    );
    let red = objects
        .iter()
        .find(|o| o["kind"] == "block" && o["color"] == "red")
        .expect("a red block");
    // 4 cm blocks resting on the table (top at z = 0).
    for i in 0..3 {
        assert!((f(&red["size"][i]) - 0.04).abs() < 1e-9, "{red}");
    }
    assert!(
        (f(&red["position"][2]) - 0.02).abs() < 0.005,
        "block not resting on the table: {red}"
    );
    // /clock (rosgraph_msgs/Clock, for use_sim_time) advances with the simulation.
    let clock: Vec<f64> = r["clock"].as_array().unwrap().iter().map(f).collect();
    assert!(clock.len() >= 20, "{clock:?}");
    assert!(
        clock.windows(2).all(|w| w[1] > w[0]),
        "/clock must advance: {clock:?}"
    );
}

#[test]
fn setting_the_scene_file_resets_the_cell_and_a_bad_one_or_one_while_moving_changes_nothing() {
    let d = domain(121);
    let _sim = start_sim(d, &[]);
    let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let ids = |r: &Value| {
        let mut ids: Vec<String> = r["objects"].as_object().unwrap().keys().cloned().collect();
        ids.sort();
        ids
    };
    let joints =
        |r: &Value| -> Vec<f64> { r["joints"].as_array().unwrap().iter().map(f).collect() };

    let missing = "/nonexistent/scene.yaml";
    let bad = run_rclpy(SCRIPT, &["set-scene", "--file", missing], d, T);
    assert!(bad.get("error").is_none(), "{bad}");
    assert_eq!(bad["successful"], false, "{bad}");
    let reason = bad["reason"].as_str().unwrap();
    assert!(
        reason.contains("scene_file") && reason.contains(missing),
        "{reason}"
    );
    let default_ids = ids(&bad);
    assert!(
        default_ids.contains(&"green_bin".to_string()),
        "{default_ids:?}"
    );
    let home = joints(&bad);

    let other = assets.join("two_blocks_obstacle.yaml");
    let other = other.to_str().unwrap();
    let moving = run_rclpy(
        SCRIPT,
        &["set-scene", "--file", other, "--while-moving"],
        d,
        T,
    );
    assert_eq!(moving["successful"], false, "{moving}");
    assert!(
        moving["reason"].as_str().unwrap().contains("moving"),
        "{moving}"
    );
    assert_eq!(ids(&moving), default_ids, "a refused change kept the scene");
    assert!(
        (joints(&moving)[0] - home[0]).abs() > 0.1,
        "the arm was driven: {moving}"
    );

    let reset = run_rclpy(SCRIPT, &["set-scene", "--file", other], d, T);
    assert_eq!(reset["successful"], true, "{reset}");
    let want: Vec<String> = [
        "blue_bin",
        "blue_block",
        "pillar",
        "red_bin",
        "red_block",
        "table",
    ]
    .map(String::from)
    .to_vec();
    assert_eq!(ids(&reset), want, "{reset}");
    for (q, h) in joints(&reset).iter().zip(&home) {
        assert!(
            (q - h).abs() < 1e-3,
            "the arm is back at its initial positions: {reset}"
        );
    }
    assert_eq!(
        reset["clock_monotonic"], true,
        "/clock never goes back: {reset}"
    );
    assert!(
        f(&reset["clock_after"]) > f(&reset["clock_before"]),
        "{reset}"
    );
}
