//! agilebot_bridge: the DDS shell around [`agilebot_bridge::Bridge`].
//!
//! Subscribes /joint_velocity_cmd and /gripper_cmd; publishes /joint_states (from the
//! controller's feedback), /scene (from the scene file), /robot_description and
//! /task_status (refusals, alarms and stops), as sim_node does. The sidecar connects to
//! the socket `sidecar_socket`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use agilebot_bridge::{AgilebotBridgeParams, Bridge, LinkEvent, Severity, SidecarLink};
use anyhow::{Context as _, Result};
use arm_cell::{AssetRoot, Scene, TaskState};
use arm_model::RobotModel;
use arm_planner_msgs::convert::{self, joint_state_msg, scene_msg, task_status};
use arm_planner_msgs::{arm_planner_msgs as apm, sensor_msgs, std_msgs};
use arm_planner_runtime::{header, qos, NodeConfig, RosNode};

fn main() -> Result<()> {
    let args = RosNode::args_from_env()?;
    let assets = AssetRoot::locate()?;
    // The URDF's limits are the joint_limits defaults, so find which URDF comes first.
    let urdf = NodeConfig::peek("agilebot_bridge", &args, "urdf_file")?
        .and_then(|v| v.as_str().map(PathBuf::from))
        .unwrap_or_else(|| assets.urdf());
    let mut model = RobotModel::from_urdf_file(&urdf)?;
    let defaults = AgilebotBridgeParams::defaults(&assets, &urdf, &model);
    let (mut node, params) = RosNode::with_parameters("agilebot_bridge", args, &defaults)?;

    let urdf_xml = std::fs::read_to_string(&params.urdf_file)
        .with_context(|| format!("reading URDF {}", params.urdf_file))?;
    model.apply_limit_overlay(&params.joint_limits)?;
    let scene = Scene::from_yaml_file(&params.scene_file)?;
    let finger_names: Vec<String> = model
        .gripper_joints()
        .iter()
        .map(|j| j.name.clone())
        .collect();
    let bridge_config = params.bridge_config(&model)?;
    let joint_names = bridge_config.joint_names.clone();
    let mut bridge = Bridge::new(bridge_config);
    if let Some(guard) = params.collision_guard(&model, &scene)? {
        bridge = bridge.with_guard(guard);
    }
    let socket = params.sidecar_socket.clone();
    let link = SidecarLink::listen(std::path::Path::new(&socket))?;

    let cmd_sub = node.subscription::<apm::JointVelocity>("joint_velocity_cmd", qos::command())?;
    let grip_sub = node.subscription::<apm::GripperCommand>("gripper_cmd", qos::command())?;
    let task_sub = node.subscription::<apm::TaskStatus>("task_status", qos::task_status())?;
    let joint_pub =
        node.publisher::<sensor_msgs::JointState>("joint_states", qos::joint_states())?;
    let scene_pub = node.publisher::<apm::Scene>("scene", qos::scene())?;
    let description_pub =
        node.publisher::<std_msgs::String>("robot_description", qos::robot_description())?;
    let status_pub = node.publisher::<apm::TaskStatus>("task_status", qos::task_status())?;
    node.spawn_background()?;
    description_pub
        .publish(std_msgs::String { data: urdf_xml })
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;

    let state_period = 1.0 / params.joint_state_rate;
    let scene_period = 1.0 / params.scene_rate;
    let frame_id = params.frame_id.clone();
    let shutdown = node.shutdown();
    let changes = node.parameter_changes();
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let (mut next_state, mut next_scene) = (0.0, 0.0);
    // The task rl_planner is executing (from /task_status), so a stop fails that task.
    let mut current_task = String::new();
    tracing::info!("waiting for the sidecar on {socket}");

    while !shutdown.requested() {
        let now = clock();
        while let Ok(change) = changes.try_recv() {
            match change.name.as_str() {
                "servo_on" if change.value.as_bool() == Some(true) => {
                    tracing::info!("servo_on requested");
                    bridge.request_servo_on();
                }
                "reset_alarms" if change.value.as_bool() == Some(true) => {
                    tracing::info!("servo_reset and alarm reset requested");
                    bridge.request_reset();
                }
                "speed_override" => {
                    if let Some(f) = change.value.as_f64() {
                        bridge.set_speed_override(f);
                    }
                }
                _ => {}
            }
        }
        for event in link.poll() {
            let close = match event {
                LinkEvent::Connected => {
                    bridge.on_link_connected(now);
                    false
                }
                LinkEvent::Message(msg) => bridge.on_message(*msg, now),
                LinkEvent::BadFrame(e) => bridge.on_bad_frame(&e, now),
                LinkEvent::Closed(why) => {
                    bridge.on_link_closed(&why, now);
                    false
                }
            };
            if close {
                for msg in bridge.drain_outbound() {
                    let _ = link.send(&msg);
                }
                link.close();
                bridge.on_link_closed("closed by the node", now);
            }
        }
        while let Ok(Some((msg, _))) = task_sub.take() {
            match convert::task_state(msg.state) {
                Some(TaskState::Executing | TaskState::Planning) => current_task = msg.task_id,
                _ if msg.task_id == current_task => current_task.clear(),
                _ => {}
            }
        }
        while let Ok(Some((msg, _))) = cmd_sub.take() {
            bridge.on_joint_velocity(&msg.name, &msg.velocity, now);
        }
        while let Ok(Some((msg, _))) = grip_sub.take() {
            bridge.on_gripper(msg.close, now);
        }
        bridge.tick(now);
        for msg in bridge.drain_outbound() {
            if let Err(e) = link.send(&msg) {
                tracing::debug!("to the sidecar ({}): {e}", msg.request_name());
            }
        }
        for r in bridge.drain_reports() {
            let more = if r.suppressed > 0 {
                format!(" ({} similar not shown)", r.suppressed)
            } else {
                String::new()
            };
            match r.severity {
                Severity::Info => tracing::info!("{}{more}", r.message),
                Severity::Warning => tracing::warn!("{}{more}", r.message),
                Severity::Error => {
                    tracing::error!("{}{more}", r.message);
                    let msg = task_status(
                        header(&node, ""),
                        &current_task,
                        TaskState::Failed,
                        0,
                        format!("agilebot_bridge: {}", r.message),
                    );
                    if let Err(e) = status_pub.publish(msg) {
                        tracing::warn!("/task_status: {e:?}");
                    }
                }
            }
        }
        if now >= next_state {
            next_state = (next_state + state_period).max(now - state_period);
            if let Some(js) = bridge.joint_state(now) {
                let fingers = vec![js.fingers; finger_names.len()];
                let msg: sensor_msgs::JointState = joint_state_msg(
                    header(&node, ""),
                    (&joint_names, &js.position, &js.velocity),
                    (&finger_names, &fingers),
                );
                if let Err(e) = joint_pub.publish(msg) {
                    tracing::warn!("/joint_states: {e:?}");
                }
            }
        }
        if now >= next_scene {
            next_scene = now + scene_period;
            if let Err(e) = scene_pub.publish(scene_msg(&scene, header(&node, &frame_id))) {
                tracing::warn!("/scene: {e:?}");
            }
        }
        // 2 ms: segments are due every 10 ms and kept lead_segments ahead.
        std::thread::sleep(Duration::from_millis(2));
    }
    // Leave the arm at rest: a stop the sidecar passes on to the controller.
    let _ = link.send(&agilebot_bridge::protocol::ToSidecar::Stop {
        reason: "agilebot_bridge shutting down".into(),
    });
    tracing::info!("agilebot_bridge stopping");
    Ok(())
}
