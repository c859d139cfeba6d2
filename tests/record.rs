//! `record` writes MCAP that an independent reader understands: sim_node runs, `record`
//! records it for a few seconds over DDS, and Foxglove's Python MCAP reader with its ROS 2
//! decoder (tests/rclpy/read_mcap.py) decodes every message from the ros2msg schemas.

mod support;

use std::process::Command;
use std::time::{Duration, Instant};

use support::{bin, domain, repo, ros_env, Proc};

#[test]
fn a_recording_decodes_with_foxglove_s_reader() {
    let d = domain(62);
    let out = std::env::temp_dir().join(format!("arm_planner_record_{}.mcap", std::process::id()));
    let mut sim = Command::new(bin("sim_node"));
    sim.current_dir(repo())
        .args(["--ros-args", "--params-file", "params/sim_node.yaml"]);
    ros_env(&mut sim, d);
    let mut sim = Proc::spawn("sim_node", sim);

    let mut rec = Command::new(bin("record"));
    rec.arg(&out).args(["--duration", "4"]);
    ros_env(&mut rec, d);
    let mut rec = Proc::spawn("record", rec);
    let end = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = rec.child.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < end, "record did not stop after --duration");
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(status.success(), "record exited with {status}");
    sim.terminate(Duration::from_secs(5));

    let read = Command::new(repo().join(".venv/bin/python"))
        .arg(repo().join("tests/rclpy/read_mcap.py"))
        .arg(&out)
        .output()
        .expect("running read_mcap.py");
    assert!(
        read.status.success(),
        "the reader failed: {}",
        String::from_utf8_lossy(&read.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&read.stdout).unwrap();
    assert_eq!(v["profile"], "ros2");
    let js = &v["topics"]["/joint_states"];
    assert_eq!(js["schema"], "sensor_msgs/msg/JointState");
    assert_eq!(js["encoding"], "ros2msg");
    assert_eq!(js["message_encoding"], "cdr");
    // 100 Hz for 4 s, less discovery.
    let n = js["count"].as_u64().unwrap();
    assert!(n >= 150, "only {n} joint states recorded");
    let names: Vec<&str> = js["first"]["name"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(
        &names[..6],
        ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"]
    );
    let q: Vec<f64> = js["first"]["position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_f64().unwrap())
        .collect();
    for (got, want) in q.iter().zip(arm_cell::HOME) {
        assert!(
            (got - want).abs() < 1e-3,
            "decoded joint position {got}, sim at {want}"
        );
    }
    for (topic, schema) in [
        ("/scene", "arm_planner_msgs/msg/Scene"),
        ("/robot_description", "std_msgs/msg/String"),
    ] {
        assert_eq!(v["topics"][topic]["schema"], schema, "{topic}: {v}");
        assert!(v["topics"][topic]["count"].as_u64().unwrap() >= 1);
    }
    let scene_fields = v["topics"]["/scene"]["fields"].to_string();
    assert!(scene_fields.contains("objects"), "{scene_fields}");
    let _ = std::fs::remove_file(&out);
}
