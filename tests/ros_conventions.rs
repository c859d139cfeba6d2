//! The graph keeps the ROS 2 conventions a user's tools rely on, checked with rclpy:
//! `/clock` has one type, the standard one; every accepted parameter change is announced
//! on `/parameter_events` with the standard profile, and a change of a parameter's type is
//! refused; every binary answers `--help` with its usage and starts no node; every node
//! stopped by SIGTERM exits 0 without an error in its log.

mod support;

use std::process::Command;
use std::time::Duration;

use support::graph::{node, node_command};
use support::{bin, domain, error_lines, rclpy, ros_env, Proc};

#[test]
fn clock_has_one_type_the_standard_one_and_ticks() {
    let d = domain(111);
    let _sim = node("sim_node", d, &[]);
    let _planner = node("task_planner", d, &["-p", "planner:=offline"]);
    let check = Proc::spawn(
        "ros_conventions",
        rclpy("tests/rclpy/ros_conventions.py", &["clock"], d),
    );
    let v = check.wait_json(Duration::from_secs(90), |v| v.get("types").is_some());
    assert_eq!(
        v["types"],
        serde_json::json!(["rosgraph_msgs/msg/Clock"]),
        "`ros2 topic echo /clock` needs one type: {v}"
    );
    assert!(v["subscribers"].as_u64().unwrap() >= 2, "{v}");
    assert!(v["received"].as_u64().unwrap() >= 5, "{v}");
    assert_eq!(v["increasing"], true, "{v}");
}

#[test]
fn a_parameter_change_is_announced_and_a_type_change_refused() {
    let d = domain(112);
    let _sim = node("sim_node", d, &[]);
    let check = Proc::spawn(
        "ros_conventions",
        rclpy(
            "tests/rclpy/ros_conventions.py",
            &["parameter_events", "/sim_node", "watchdog_timeout", "0.25"],
            d,
        ),
    );
    let v = check.wait_json(Duration::from_secs(90), |v| v.get("set_ok").is_some());
    assert_eq!(v["set_ok"], true, "{v}");
    assert_eq!(v["wrong_ok"], false, "an integer for a double: {v}");
    let reason = v["wrong_reason"].as_str().unwrap();
    assert!(
        reason.contains("watchdog_timeout")
            && reason.contains("double")
            && reason.contains("integer"),
        "{reason}"
    );
    let events = v["events"].as_array().unwrap();
    assert_eq!(
        events.len(),
        1,
        "one event, for the one accepted change: {v}"
    );
    assert_eq!(
        events[0]["changed"],
        serde_json::json!([{ "name": "watchdog_timeout", "value": ["double", 0.25] }]),
        "{v}"
    );
    let ours: Vec<&serde_json::Value> = v["writers"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| w["node"] == "/sim_node")
        .collect();
    assert_eq!(ours.len(), 1, "{v}");
    assert_eq!(
        ours[0]["durability"], "volatile",
        "the parameter-events profile: {v}"
    );
    assert_eq!(ours[0]["reliability"], "reliable", "{v}");
}

#[test]
fn every_binary_answers_help_and_starts_no_node() {
    let d = domain(113);
    let watch = Proc::spawn(
        "ros_conventions",
        rclpy("tests/rclpy/ros_conventions.py", &["watch_nodes", "20"], d),
    );
    watch.wait_json(Duration::from_secs(60), |v| v.get("watching").is_some());
    let cwd = std::env::temp_dir().join(format!("arm_planner_help_{}", std::process::id()));
    std::fs::create_dir_all(&cwd).unwrap();
    let nodes = [
        ("sim_node", "watchdog_timeout"),
        ("rl_planner", "precision_radius"),
        ("task_planner", "llm.base_url"),
        ("agilebot_bridge", "velocity_cap_fraction"),
        ("interop_node", "label"),
    ];
    for (binary, parameter) in nodes {
        for flag in ["--help", "-h"] {
            let mut cmd = Command::new(bin(binary));
            cmd.arg(flag).current_dir(&cwd);
            ros_env(&mut cmd, d);
            let out = cmd.output().unwrap();
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(out.status.success(), "{binary} {flag}: {}", out.status);
            assert!(text.starts_with(&format!("{binary}: ")), "{binary}: {text}");
            assert!(text.contains("--params-file FILE"), "{binary}: {text}");
            assert!(
                text.contains(&format!("  {parameter} (")),
                "{binary}: {text}"
            );
        }
    }
    // The same from inside the ROS 2 arguments, as `rcl` takes it.
    let mut cmd = Command::new(bin("sim_node"));
    cmd.args(["--ros-args", "--help"]).current_dir(&cwd);
    ros_env(&mut cmd, d);
    assert!(cmd.output().unwrap().status.success());
    for tool in ["record", "launch", "instruct"] {
        let mut cmd = Command::new(bin(tool));
        cmd.arg("--help").current_dir(&cwd);
        ros_env(&mut cmd, d);
        let out = cmd.output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{tool} --help: {}", out.status);
        assert!(
            text.starts_with(&format!("usage: {tool} ")),
            "{tool}: {text}"
        );
    }
    let left: Vec<_> = std::fs::read_dir(&cwd).unwrap().collect();
    assert!(left.is_empty(), "--help wrote files: {left:?}");
    let seen = watch.wait_json(Duration::from_secs(60), |v| v.get("nodes").is_some());
    assert_eq!(
        seen["nodes"],
        serde_json::json!([]),
        "--help started a node: {seen}"
    );
    std::fs::remove_dir_all(cwd).ok();
}

#[test]
fn every_node_stopped_by_sigterm_exits_0_and_logs_no_error_on_the_way_out() {
    // Each node disposes of its DDS participant when it stops; an endpoint dropped after
    // it must not turn a clean stop into error lines.
    let d = domain(124);
    let names = [
        "sim_node",
        "rl_planner",
        "task_planner",
        "robot_state_publisher",
        "cell_markers",
    ];
    let logs = std::env::temp_dir().join(format!("arm_planner_clean_stop_{}", std::process::id()));
    std::fs::create_dir_all(&logs).unwrap();
    let log_of = |name: &str| logs.join(format!("{name}.log"));
    let mut nodes: Vec<Proc> = names
        .iter()
        .map(|n| {
            let log = std::fs::File::create(log_of(n)).unwrap();
            Proc::spawn_logging_to(n, node_command(n, d, &[]), log)
        })
        .collect();
    for p in &nodes {
        let end = std::time::Instant::now() + Duration::from_secs(30);
        while !std::fs::read_to_string(log_of(&p.name))
            .unwrap_or_default()
            .contains("started on ROS_DOMAIN_ID")
        {
            assert!(std::time::Instant::now() < end, "{} did not start", p.name);
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    // Long enough for every node to match the others' endpoints.
    std::thread::sleep(Duration::from_secs(3));
    for p in &mut nodes {
        let status = p
            .terminate(Duration::from_secs(10))
            .unwrap_or_else(|| panic!("{} did not stop on SIGTERM", p.name));
        assert!(status.success(), "{} exited with {status}", p.name);
        let log = std::fs::read_to_string(log_of(&p.name)).unwrap();
        let errors = error_lines(&log);
        assert!(
            errors.is_empty(),
            "{} logged errors while stopping: {errors:#?}",
            p.name
        );
    }
    let _ = std::fs::remove_dir_all(&logs);
}
