//! DDS Security on the running graph (issue 8, item 5): a keystore from scripts/keystore.sh,
//! the nodes each in its own enclave (authentication, access control, encryption by rustdds'
//! builtin plugins); a whole pick-and-place runs secured, while a participant without
//! credentials (rclpy: its Fast DDS wheel has no security at all) can neither read
//! /joint_states nor move the arm, and an authenticated enclave without the permission
//! cannot even create a /joint_velocity_cmd writer (nor an agent's a /approve_plan client);
//! and a secured participant making topics and writers at once does not deadlock.

mod support;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use arm_planner_msgs::{arm_planner_msgs as apm, sensor_msgs, std_srvs};
use arm_planner_runtime::context::{DiscoveryConfig, DiscoveryRange, SecurityConfig};
use arm_planner_runtime::{qos, NodeConfig, RosArgs, RosNode};
use ros2_client::dds::rustdds;
use serde_json::json;
use support::graph::{node_command, Monitor, AT_REST};
use support::{bin, domain, repo, ros_env, Proc};

/// The environment of a process in `enclave`.
fn secured<'a>(cmd: &'a mut Command, keystore: &Path, enclave: &str) -> &'a mut Command {
    cmd.env("ROS_SECURITY_ENABLE", "true")
        .env("ROS_SECURITY_STRATEGY", "Enforce")
        .env("ROS_SECURITY_KEYSTORE", keystore)
        .env("ROS_SECURITY_ENCLAVE_OVERRIDE", enclave)
}

fn secure_node(name: &str, d: u16, keystore: &Path, extra: &[&str]) -> Proc {
    let mut cmd = node_command(name, d, extra);
    secured(&mut cmd, keystore, &format!("/arm_planner/{name}"));
    Proc::spawn(name, cmd)
}

/// A node in this test process, in `enclave` (the environment is read when it starts).
fn in_process_node(name: &str, d: u16, keystore: &Path, enclave: &str) -> RosNode {
    std::env::set_var("ROS_DOMAIN_ID", d.to_string());
    std::env::set_var("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
    std::env::set_var("ROS_SECURITY_ENABLE", "true");
    std::env::set_var("ROS_SECURITY_STRATEGY", "Enforce");
    std::env::set_var("ROS_SECURITY_KEYSTORE", keystore);
    std::env::set_var("ROS_SECURITY_ENCLAVE_OVERRIDE", enclave);
    let args = RosArgs::parse([name]).unwrap();
    let mut node = RosNode::start(NodeConfig::new(name, vec![], args).unwrap())
        .unwrap_or_else(|e| panic!("{name} in {enclave}: {e}"));
    node.spawn_background().unwrap();
    node
}

fn max_speed(msg: &sensor_msgs::JointState) -> f64 {
    msg.velocity.iter().take(6).fold(0.0, |m, v| m.max(v.abs()))
}

#[test]
fn the_graph_runs_secured_and_a_node_without_credentials_can_neither_read_nor_command() {
    let d = domain(95);
    let keystore = make_keystore("graph");

    let _sim = secure_node("sim_node", d, &keystore, &[]);
    // An observer with read-only permissions sees the arm (authenticated, decrypted)...
    let mut observer = in_process_node("observer", d, &keystore, "/arm_planner/observer");
    let states = observer
        .subscription::<sensor_msgs::JointState>("joint_states", qos::joint_states())
        .unwrap();
    let first = Instant::now();
    let mut seen = 0;
    while seen < 50 && first.elapsed() < Duration::from_secs(30) {
        while let Ok(Some(_)) = states.take() {
            seen += 1;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(seen >= 50, "the observer got {seen} /joint_states in 30 s");
    // ... but may not command it: access control refuses the writer.
    let refused = observer
        .publisher::<apm::JointVelocity>("joint_velocity_cmd", qos::command())
        .err()
        .map(|e| e.to_string())
        .expect("the observer enclave created a /joint_velocity_cmd writer");
    assert!(refused.contains("not allowed"), "{refused}");
    eprintln!("observer enclave, /joint_velocity_cmd writer: {refused}");

    // An agent's enclave (mcp_server's) may send goals and stop the arm, but not approve
    // its own plans, nor command the arm directly.
    let mut agent = in_process_node("agent", d, &keystore, "/arm_planner/mcp_server");
    agent
        .action_client::<apm::ExecuteInstructionGoal, apm::ExecuteInstructionResult, apm::ExecuteInstructionFeedback>(
            "execute_instruction",
            "arm_planner_msgs",
            "ExecuteInstruction",
        )
        .expect("the agent's enclave may use the action");
    agent
        .service_client::<std_srvs::Trigger>("stop")
        .expect("the agent's enclave may call /stop");
    for service in ["approve_plan", "reject_plan"] {
        let refused = agent
            .service_client::<std_srvs::Trigger>(service)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_else(|| panic!("the agent's enclave made a /{service} client"));
        assert!(refused.contains("not allowed"), "{refused}");
    }
    assert!(agent
        .publisher::<apm::JointVelocity>("joint_velocity_cmd", qos::command())
        .is_err());
    drop(agent);

    // rclpy without credentials: nothing read, and what it commands does not move the arm.
    let mut outsider = Monitor::start(d);
    let drive_start = Instant::now();
    let mut outsider_max = 0.0f64;
    while drive_start.elapsed() < Duration::from_secs(3) {
        outsider.send(json!({"joint_velocity": {
            "name": ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"],
            "velocity": [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]}}));
        while let Ok(Some((s, _))) = states.take() {
            outsider_max = outsider_max.max(max_speed(&s));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    outsider.record_for(Duration::from_millis(300));
    let outsider_states = outsider.of_kind("j").count();
    assert_eq!(
        outsider_states, 0,
        "rclpy without credentials read /joint_states"
    );
    assert!(
        outsider_max < AT_REST,
        "the outsider's commands moved the arm at {outsider_max} rad/s"
    );
    drop(outsider);

    // The same command from the executor's enclave does move it (so the above means
    // something), and the arm's watchdog stops it when the commands stop.
    let mut commander = in_process_node("commander", d, &keystore, "/arm_planner/rl_planner");
    let cmd = commander
        .publisher::<apm::JointVelocity>("joint_velocity_cmd", qos::command())
        .unwrap();
    let start = Instant::now();
    let mut moved = 0.0f64;
    while start.elapsed() < Duration::from_secs(6) && moved < 0.2 {
        let _ = cmd.publish(apm::JointVelocity {
            header: Default::default(),
            name: (1..=6).map(|i| format!("joint{i}")).collect(),
            velocity: vec![0.3, 0.0, 0.0, 0.0, 0.0, 0.0],
        });
        while let Ok(Some((s, _))) = states.take() {
            moved = moved.max(max_speed(&s));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        moved > 0.2,
        "a credentialed command did not move the arm ({moved} rad/s)"
    );
    eprintln!("credentialed /joint_velocity_cmd moved joint1 at {moved:.3} rad/s; the outsider's: {outsider_max:.4}");

    // The whole graph, secured: plan, execute, the block in the bin.
    // With security on, rustdds once held /joint_states back just over the shipped 0.2 s
    // feedback_timeout mid-task (1 of 4 runs, a fresh-clone CI run): secured graphs need a
    // longer one (issue 8 note), given here as a deployment would.
    let _rl = secure_node("rl_planner", d, &keystore, &["-p", "feedback_timeout:=0.5"]);
    let _tp = secure_node("task_planner", d, &keystore, &["-p", "planner:=offline"]);
    let mut instruct = Command::new(bin("instruct"));
    instruct.args([
        "put the red block in the blue bin",
        "--timeout",
        "120",
        "--json",
    ]);
    ros_env(&mut instruct, d);
    secured(&mut instruct, &keystore, "/arm_planner/operator");
    let out = instruct.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let result: serde_json::Value = stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| {
            panic!(
                "no JSON from instruct:\n{stdout}\n{}",
                String::from_utf8_lossy(&out.stderr)
            )
        });
    assert_eq!(result["state"], "SUCCEEDED", "{result}");
    let red = result["blocks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["id"] == "red_block")
        .unwrap();
    assert_eq!(red["bin"], "blue_bin", "{result}");
    eprintln!(
        "secured pick-and-place: {} m in {} s",
        result["path_length"], result["elapsed"]
    );
    drop(commander);
    drop(observer);
    std::fs::remove_dir_all(&keystore).ok();
}

#[test]
fn enforce_without_the_enclave_files_refuses_to_start() {
    let d = domain(96);
    let empty = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("empty_keystore_{}", std::process::id()));
    std::fs::create_dir_all(empty.join("enclaves")).unwrap();
    let mut cmd = Command::new(bin("sim_node"));
    ros_env(&mut cmd, d);
    secured(&mut cmd, &empty, "/arm_planner/sim_node");
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "sim_node started without its enclave"
    );
    assert!(
        stderr.contains("Enforce") && stderr.contains("cert.pem"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&empty).ok();
}

/// A keystore for this test process (scripts/keystore.sh).
fn make_keystore(tag: &str) -> std::path::PathBuf {
    let keystore = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("keystore_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&keystore);
    let made = Command::new("bash")
        .arg(repo().join("scripts/keystore.sh"))
        .arg(&keystore)
        .output()
        .expect("keystore.sh runs");
    assert!(
        made.status.success(),
        "keystore.sh failed:\n{}",
        String::from_utf8_lossy(&made.stderr)
    );
    keystore
}

#[test]
fn topics_and_writers_made_at_once_on_one_secured_participant_do_not_deadlock() {
    // Regression: rustdds 0.15.1 took the security plugins' lock and then the participant's
    // to make a writer or reader, and create_topic the other way round; a secured node whose
    // background task made a subscription while its owner made an action client hung for
    // good (vendor/README.md).
    let keystore = make_keystore("lock_order");
    let vars = |k: &str| match k {
        "ROS_SECURITY_ENABLE" => Some("true".to_string()),
        "ROS_SECURITY_STRATEGY" => Some("Enforce".to_string()),
        "ROS_SECURITY_KEYSTORE" => Some(keystore.display().to_string()),
        "ROS_SECURITY_ENCLAVE_OVERRIDE" => Some("/arm_planner/rl_planner".to_string()),
        _ => None,
    };
    let security = SecurityConfig::from_vars(vars)
        .expect("the enclave's files")
        .expect("security on");
    let discovery = DiscoveryConfig {
        domain_id: domain(97),
        range: DiscoveryRange::Localhost,
    };
    let context = discovery.create_context(Some(&security)).unwrap();
    let participant = context.domain_participant();
    let qos = rustdds::QosPolicyBuilder::new().build();
    let topic = participant
        .create_topic(
            "rt/joint_velocity_cmd".into(),
            "arm_planner_msgs::msg::dds_::JointVelocity_".into(),
            &qos,
            rustdds::TopicKind::NoKey,
        )
        .unwrap();
    let publisher = participant.create_publisher(&qos).unwrap();

    // Topics are made over and over while the writers are: each writer's access check then
    // meets a create_topic in its every phase.
    const WRITERS: usize = 300;
    let writing = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let (done, finished) = std::sync::mpsc::channel();
    let (p, q, d, w) = (
        participant.clone(),
        qos.clone(),
        done.clone(),
        writing.clone(),
    );
    std::thread::spawn(move || {
        let mut topics = 0;
        while w.load(std::sync::atomic::Ordering::Relaxed) {
            // Refused by the enclave's permissions or not, it takes both locks.
            let _ = p.create_topic(
                format!("rt/lock_order_{}", topics % 50),
                "std_msgs::msg::dds_::String_".into(),
                &q,
                rustdds::TopicKind::NoKey,
            );
            topics += 1;
        }
        d.send(format!("{topics} topics")).unwrap();
    });
    std::thread::spawn(move || {
        for _ in 0..WRITERS {
            let writer = publisher
                .create_datawriter_no_key_cdr::<apm::JointVelocity>(&topic, None)
                .expect("the enclave may write /joint_velocity_cmd");
            drop(writer);
        }
        writing.store(false, std::sync::atomic::Ordering::Relaxed);
        done.send(format!("{WRITERS} writers")).unwrap();
    });
    for _ in 0..2 {
        let made = finished.recv_timeout(Duration::from_secs(120)).expect(
            "deadlocked: making topics and writers at once on one secured participant \
             did not finish in 120 s",
        );
        eprintln!("{made} made");
    }
    std::fs::remove_dir_all(&keystore).ok();
}
