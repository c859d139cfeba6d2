//! Scaffolding node for the interop tests in tests/: it exercises the node runtime
//! (names, remaps, parameters, QoS) against rclpy until the real nodes replace it.
//!
//! - prints every /instruction it receives as a JSON line on stdout;
//! - echoes /subgoals to /subgoals_echo and /task_status to /task_status_echo;
//! - publishes sensor_msgs/JointState on /joint_states at `joint_state_rate` Hz.

use std::time::{Duration, Instant};

use anyhow::Context as _;
use arm_planner_msgs::{arm_planner_msgs as apm, sensor_msgs, std_msgs};
use arm_planner_runtime::{header, qos, ParamSpec, RosNode};
use futures::{FutureExt, StreamExt};

fn specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec::new("joint_state_rate", 100.0, "Rate of /joint_states (Hz)").range(1.0, 1000.0),
        ParamSpec::new("label", "probe", "Free text, changeable live"),
        ParamSpec::new("robot_model", "gbt_c5a", "Robot model; fixed at start-up").read_only(),
        ParamSpec::new(
            "joint_names",
            ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"]
                .map(String::from)
                .to_vec(),
            "Joint names published on /joint_states",
        )
        .read_only(),
    ]
}

fn emit(topic: &str, value: &impl serde::Serialize) {
    let line = serde_json::json!({ "topic": topic, "msg": value });
    println!("{line}");
}

fn main() -> anyhow::Result<()> {
    let mut node =
        RosNode::from_env_args("interop_node", specs()).context("starting interop_node")?;
    let instruction = node.subscription::<std_msgs::String>("instruction", qos::instruction())?;
    let subgoals = node.subscription::<apm::SubgoalArray>("subgoals", qos::subgoals())?;
    let subgoals_echo = node.publisher::<apm::SubgoalArray>("subgoals_echo", qos::subgoals())?;
    let status = node.subscription::<apm::TaskStatus>("task_status", qos::task_status())?;
    let status_echo = node.publisher::<apm::TaskStatus>("task_status_echo", qos::task_status())?;
    let joint_states =
        node.publisher::<sensor_msgs::JointState>("joint_states", qos::joint_states())?;
    node.spawn_background()?;
    let shutdown = node.shutdown();
    let changes = node.parameter_changes();
    let names: Vec<String> = node.param("joint_names")?;
    emit(
        "ready",
        &serde_json::json!({ "node": node.fully_qualified_name(), "joint_states": node.resolve("joint_states")? }),
    );

    smol::block_on(async {
        let mut instruction = std::pin::pin!(instruction.async_stream());
        let mut subgoals = std::pin::pin!(subgoals.async_stream());
        let mut status = std::pin::pin!(status.async_stream());
        let mut period = Duration::from_secs_f64(1.0 / node.param::<f64>("joint_state_rate")?);
        let mut next = Instant::now();
        let start = Instant::now();
        let mut seq: u64 = 0;
        loop {
            futures::select! {
                sig = shutdown.wait().fuse() => {
                    tracing::info!("signal {sig}: shutting down");
                    break;
                }
                m = instruction.select_next_some() => match m {
                    Ok((msg, _)) => emit("/instruction", &msg),
                    Err(e) => tracing::warn!("instruction: {e:?}"),
                },
                m = subgoals.select_next_some() => match m {
                    Ok((msg, _)) => {
                        emit("/subgoals", &msg);
                        subgoals_echo.async_publish(msg).await.map_err(|e| anyhow::anyhow!("{e:?}"))?;
                    }
                    Err(e) => tracing::warn!("subgoals: {e:?}"),
                },
                m = status.select_next_some() => match m {
                    Ok((msg, _)) => {
                        emit("/task_status", &msg);
                        status_echo.async_publish(msg).await.map_err(|e| anyhow::anyhow!("{e:?}"))?;
                    }
                    Err(e) => tracing::warn!("task_status: {e:?}"),
                },
                c = changes.recv().fuse() => if let Ok(c) = c {
                    emit("parameter", &serde_json::json!({ "name": c.name, "value": c.value.to_string() }));
                    if c.name == "joint_state_rate" {
                        period = Duration::from_secs_f64(1.0 / node.param::<f64>("joint_state_rate")?);
                    }
                },
                _ = FutureExt::fuse(smol::Timer::at(next)) => {
                    next += period;
                    let t = start.elapsed().as_secs_f64();
                    let position: Vec<f64> = (0..names.len()).map(|i| (t + i as f64).sin()).collect();
                    let velocity: Vec<f64> = (0..names.len()).map(|i| (t + i as f64).cos()).collect();
                    let msg = sensor_msgs::JointState {
                        header: header(&node, &format!("seq_{seq}")),
                        name: names.clone(),
                        position,
                        velocity,
                        effort: vec![],
                    };
                    seq += 1;
                    if let Err(e) = joint_states.publish(msg) {
                        tracing::warn!("joint_states: {e:?}");
                    }
                }
            }
        }
        Ok::<_, anyhow::Error>(())
    })?;
    Ok(())
}
