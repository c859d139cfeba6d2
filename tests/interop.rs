//! Interop with the real rclpy (ROS 2 Jazzy wheels on Fast DDS) over real DDS:
//! a Rust node built on arm_planner_runtime on one side, rclpy scripts on the other.

mod support;

use std::process::Command;
use std::time::Duration;

use serde_json::Value;
use support::graph::now;
use support::{bin, domain, rclpy, ros_env, run_rclpy, strings, Proc};

const SCRIPT: &str = "tests/rclpy/interop.py";
const T: Duration = Duration::from_secs(40);

fn start_node(domain: u16, ros_args: &[&str]) -> (Proc, Value) {
    let mut cmd = Command::new(bin("interop_node"));
    cmd.arg("--ros-args").args(ros_args);
    ros_env(&mut cmd, domain);
    let node = Proc::spawn("interop_node", cmd);
    let ready = node.wait_json(T, |v| v["topic"] == "ready");
    (node, ready)
}

fn no_error(v: &Value) {
    assert!(v.get("error").is_none(), "rclpy side failed: {v}");
}

#[test]
fn instruction_published_like_ros2_topic_pub_reaches_the_rust_node() {
    let d = domain(1);
    let (node, _) = start_node(d, &[]);
    // `ros2 topic pub --once /instruction std_msgs/String "{data: '...'}"`, with the
    // default QoS and with a transient-local, depth-1 publisher.
    let r = run_rclpy(
        SCRIPT,
        &["pub-instruction", "--data", "pick up the red block"],
        d,
        T,
    );
    no_error(&r);
    let got = node.wait_json(T, |v| v["topic"] == "/instruction");
    assert_eq!(got["msg"]["data"], "pick up the red block");

    let zh = "把红色方块放到蓝色箱子里";
    let r = run_rclpy(
        SCRIPT,
        &[
            "pub-instruction",
            "--data",
            zh,
            "--durability",
            "transient_local",
            "--depth",
            "1",
        ],
        d,
        T,
    );
    no_error(&r);
    let got = node.wait_json(T, |v| v["topic"] == "/instruction");
    assert_eq!(got["msg"]["data"], zh);
}

/// The node numbers its JointState messages in header.frame_id ("seq_<n>").
fn sequence_numbers(r: &Value) -> Vec<u64> {
    let ids = r["frame_ids"].as_array().unwrap();
    ids.iter()
        .map(|f| {
            f.as_str()
                .unwrap()
                .trim_start_matches("seq_")
                .parse()
                .unwrap()
        })
        .collect()
}

fn check_joint_states(r: &Value, min_count: u64) {
    no_error(r);
    assert!(r["count"].as_u64().unwrap() >= min_count, "{r}");
    let names: Vec<&str> = strings(&r["names"]);
    assert_eq!(
        names,
        ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"]
    );
    // The node publishes position sin(t + i) and velocity cos(t + i): decoded values
    // that are garbled or shifted would break the identity.
    let pos = r["positions"].as_array().unwrap();
    let vel = r["velocities"].as_array().unwrap();
    for (p, v) in pos.iter().zip(vel) {
        let (p, v) = (p.as_f64().unwrap(), v.as_f64().unwrap());
        assert!(
            (p * p + v * v - 1.0).abs() < 1e-9,
            "position {p} velocity {v}"
        );
    }
    // Stamps advance at the publishing rate (100 Hz), whatever the receiving jitter.
    let rate = r["stamp_rate_hz"].as_f64().unwrap();
    assert!((90.0..=110.0).contains(&rate), "stamp rate {rate} Hz");
    // No gaps in the sequence for a reliable reader.
    let seqs = sequence_numbers(r);
    assert!(
        seqs.windows(2).all(|w| w[1] > w[0]),
        "out of order: {seqs:?}"
    );
}

#[test]
fn joint_states_at_100_hz_reach_rclpy_with_default_and_sensor_data_qos() {
    let d = domain(2);
    let (_node, _) = start_node(d, &[]);
    let r = run_rclpy(SCRIPT, &["echo-joint-states", "--count", "200"], d, T);
    check_joint_states(&r, 200);
    let seqs = sequence_numbers(&r);
    assert!(
        seqs.windows(2).all(|w| w[1] == w[0] + 1),
        "reliable reader lost messages: {seqs:?}"
    );

    let r = run_rclpy(
        SCRIPT,
        &[
            "echo-joint-states",
            "--count",
            "200",
            "--qos",
            "sensor_data",
        ],
        d,
        T,
    );
    check_joint_states(&r, 200);
}

/// The values rclpy sent, as the Rust node decoded them, must equal what rclpy
/// decodes from the Rust node's re-publication: both directions, value by value.
fn roundtrip(kind: &str, topic: &str, offset: u16) {
    let d = domain(offset);
    let (node, _) = start_node(d, &[]);
    let r = run_rclpy(SCRIPT, &["roundtrip", kind], d, T);
    no_error(&r);
    assert_eq!(
        r["equal"], true,
        "rclpy received something else than it sent: {r}"
    );
    let rust_side = node.wait_json(T, |v| v["topic"] == topic);
    assert_eq!(
        rust_side["msg"], r["sent"],
        "Rust decoded other values than rclpy sent"
    );
    assert_eq!(r["received"], r["sent"]);
}

#[test]
fn subgoal_array_crosses_both_ways_with_equal_values() {
    roundtrip("subgoals", "/subgoals", 3);
}

#[test]
fn task_status_crosses_both_ways_with_equal_values() {
    roundtrip("task_status", "/task_status", 4);
}

#[test]
fn rclpy_lists_the_remapped_node_and_its_topics() {
    let d = domain(5);
    let (mut node, ready) = start_node(
        d,
        &[
            "-r",
            "__node:=probe",
            "-r",
            "__ns:=/test_ns",
            "-r",
            "joint_states:=arm/joint_states",
        ],
    );
    assert_eq!(ready["msg"]["node"], "/test_ns/probe");
    let r = run_rclpy(
        SCRIPT,
        &["graph", "--name", "probe", "--ns", "/test_ns"],
        d,
        T,
    );
    assert_eq!(r["found"], true, "{r}");
    let topics = &r["topics"];
    let expect = [
        (
            "/test_ns/arm/joint_states",
            "sensor_msgs/msg/JointState",
            "pub",
        ),
        ("/test_ns/instruction", "std_msgs/msg/String", "sub"),
        (
            "/test_ns/subgoals",
            "arm_planner_msgs/msg/SubgoalArray",
            "sub",
        ),
        (
            "/test_ns/task_status",
            "arm_planner_msgs/msg/TaskStatus",
            "sub",
        ),
        (
            "/test_ns/subgoals_echo",
            "arm_planner_msgs/msg/SubgoalArray",
            "pub",
        ),
        ("/rosout", "rcl_interfaces/msg/Log", "pub"),
    ];
    for (name, ty, dir) in expect {
        let t = &topics[name];
        assert_eq!(t["types"][0], ty, "{name} in {topics}");
        assert_eq!(t[dir], true, "{name} should be a {dir}: {topics}");
    }
    assert!(
        topics.get("/test_ns/joint_states").is_none(),
        "remap not applied: {topics}"
    );
    // SIGTERM ends the node cleanly.
    let status = node
        .terminate(Duration::from_secs(5))
        .expect("node did not stop on SIGTERM");
    assert!(status.success(), "exit status {status}");
}

#[test]
fn a_node_stopped_by_sigterm_leaves_the_rclpy_graph_at_once_not_at_its_lease() {
    // A node that exits without disposing of its DDS participant stays in every peer's
    // graph (with its endpoints and the samples kept for them) until its lease ends,
    // tens of seconds; a disposed one is forgotten at once.
    let d = domain(123);
    let (mut node, _) = start_node(d, &[]);
    let watcher = Proc::spawn(
        "watch-node",
        rclpy(SCRIPT, &["watch-node", "--name", "interop_node"], d),
    );
    no_error(&watcher.wait_json(T, |v| v["k"] == "present" || v.get("error").is_some()));
    let stopped_at = now();
    let status = node
        .terminate(Duration::from_secs(5))
        .expect("node did not stop on SIGTERM");
    assert!(status.success(), "exit status {status}");
    let gone = watcher.wait_json(T, |v| v["k"] == "gone" || v.get("error").is_some());
    no_error(&gone);
    let after = gone["t"].as_f64().unwrap() - stopped_at;
    assert!(
        after < 5.0,
        "rclpy still listed the node {after:.1} s after its SIGTERM: its participant was not disposed"
    );
}

#[test]
fn rclpy_parameter_client_lists_gets_sets_and_is_refused_bad_changes() {
    let d = domain(6);
    let dir = std::env::temp_dir().join(format!("arm_planner_params_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("interop.yaml");
    std::fs::write(&file, "/**:\n  ros__parameters:\n    use_sim_time: false\nprobe:\n  ros__parameters:\n    joint_state_rate: 50.0\n").unwrap();
    let (node, _) = start_node(
        d,
        &[
            "-r",
            "__node:=probe",
            "--params-file",
            file.to_str().unwrap(),
            "-p",
            "label:=from_cli",
        ],
    );
    let r = run_rclpy(SCRIPT, &["params", "--node", "/probe"], d, T);
    no_error(&r);
    let list: Vec<&str> = strings(&r["list"]);
    assert_eq!(
        list,
        [
            "joint_names",
            "joint_state_rate",
            "label",
            "robot_model",
            "use_sim_time"
        ]
    );
    assert_eq!(
        r["get"]["joint_state_rate"], 50.0,
        "params file not applied"
    );
    assert_eq!(r["get"]["label"], "from_cli", "-p not applied");
    assert_eq!(r["set_ok"]["successful"], true);
    assert_eq!(r["after_set"], "changed");
    let changed = node.wait_json(T, |v| v["topic"] == "parameter");
    assert_eq!(
        changed["msg"]["name"], "label",
        "the node is told of live changes"
    );
    for refusal in [
        "set_wrong_type",
        "set_read_only",
        "set_out_of_range",
        "set_unknown",
    ] {
        assert_eq!(r[refusal]["successful"], false, "{refusal}: {}", r[refusal]);
        assert!(!r[refusal]["reason"].as_str().unwrap().is_empty());
    }
    assert!(r["set_wrong_type"]["reason"]
        .as_str()
        .unwrap()
        .contains("is of type double"));
    assert_eq!(
        r["after_refusals"], 50.0,
        "a refused change must change nothing"
    );
    assert_eq!(
        r["describe"]["joint_state_rate"]["description"],
        "Rate of /joint_states (Hz)"
    );
    assert_eq!(
        r["describe"]["joint_state_rate"]["range"][0],
        serde_json::json!([1.0, 1000.0])
    );
    assert_eq!(r["describe"]["robot_model"]["read_only"], true);
    // The node's log reaches /rosout, under its name, with ROS levels (INFO 20, WARN 30).
    let rosout = r["rosout"].as_array().unwrap();
    let find = |needle: &str| {
        rosout
            .iter()
            .find(|m| m["msg"].as_str().unwrap().contains(needle))
    };
    let set_line =
        find("parameter label set").unwrap_or_else(|| panic!("no rosout line: {rosout:?}"));
    assert_eq!(set_line["name"], "probe");
    assert_eq!(set_line["level"], 20);
    assert_eq!(
        find("refused parameter change").expect("refusals are logged")["level"],
        30
    );
    // DOUBLE, STRING, STRING_ARRAY, NOT_SET
    assert_eq!(r["types"], serde_json::json!([3, 4, 9, 0]));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn malformed_ros_args_and_params_files_exit_non_zero_with_a_clear_error() {
    let d = domain(7);
    let dir = std::env::temp_dir().join(format!("arm_planner_badparams_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad_type = dir.join("bad_type.yaml");
    std::fs::write(
        &bad_type,
        "interop_node:\n  ros__parameters:\n    joint_state_rate: fast\n",
    )
    .unwrap();
    let bad_yaml = dir.join("bad.yaml");
    std::fs::write(&bad_yaml, "interop_node: [unclosed\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["-p".into()], "needs a value"),
        (
            vec!["-p".into(), "joint_state_rate=5".into()],
            "not name:=value",
        ),
        (vec!["--frobnicate".into()], "unknown argument"),
        (
            vec!["-r".into(), "__node:=9bad".into()],
            "invalid node name",
        ),
        (
            vec!["-p".into(), "joint_state_rate:=fast".into()],
            "expects double",
        ),
        (
            vec!["-p".into(), "no_such:=1".into()],
            "no parameter 'no_such'",
        ),
        (
            vec!["--params-file".into(), "/nonexistent.yaml".into()],
            "/nonexistent.yaml",
        ),
        (
            vec!["--params-file".into(), bad_type.display().to_string()],
            "bad_type.yaml",
        ),
        (
            vec!["--params-file".into(), bad_yaml.display().to_string()],
            "bad.yaml",
        ),
    ];
    for (args, expect) in cases {
        let mut cmd = Command::new(bin("interop_node"));
        cmd.arg("--ros-args").args(&args);
        ros_env(&mut cmd, d);
        let out = cmd.output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(
            stderr.contains(expect),
            "{args:?}: stderr lacks '{expect}':\n{stderr}"
        );
        assert!(
            out.stdout.is_empty() || !String::from_utf8_lossy(&out.stdout).contains("ready"),
            "{args:?} started the node"
        );
    }
    std::fs::remove_dir_all(dir).ok();
}
