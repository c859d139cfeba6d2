//! sim_node: the GBT-C5A in rapier physics, with the topics of the real arm's bridge.
//!
//! Subscribes /joint_velocity_cmd and /gripper_cmd; publishes /joint_states, /scene,
//! /robot_description and /clock. The logic is in the library ([`SimExecutor`],
//! [`sim_node::node`]); this wires it to the topics.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use arm_cell::{AssetRoot, Scene};
use arm_model::RobotModel;
use arm_planner_msgs::convert::stamp_from_secs;
use arm_planner_msgs::{arm_planner_msgs as apm, rosgraph_msgs, sensor_msgs, std_msgs};
use arm_planner_runtime::{qos, NodeConfig, RosNode};
use sim_node::node::{joint_state_message, scene_message, PublishSchedule};
use sim_node::{ExecutorEvent, GraspOutcome, PhysicsConfig, SimExecutor, SimNodeParams, SimWorld};

fn main() -> Result<()> {
    let args = RosNode::args_from_env()?;
    let assets = AssetRoot::locate()?;
    // The URDF's limits are the joint_limits defaults, so find which URDF comes first.
    let urdf = NodeConfig::peek("sim_node", &args, "urdf_file")?
        .and_then(|v| v.as_str().map(PathBuf::from))
        .unwrap_or_else(|| assets.urdf());
    let model = RobotModel::from_urdf_file(&urdf)?;
    let defaults = SimNodeParams::defaults(&assets, &urdf, &model);
    // What the parameter check needs of the running simulation.
    let loaded_scene = Arc::new(Mutex::new(String::new()));
    let moving = Arc::new(AtomicBool::new(false));
    let (mut node, params) = RosNode::with_checked_parameters("sim_node", args, &defaults, {
        let (loaded_scene, moving) = (loaded_scene.clone(), moving.clone());
        move |p: &SimNodeParams| {
            p.check(
                &loaded_scene.lock().unwrap(),
                moving.load(Ordering::Relaxed),
            )
        }
    })?;

    let urdf_xml = std::fs::read_to_string(&params.urdf_file)
        .with_context(|| format!("reading URDF {}", params.urdf_file))?;
    let mut model = model;
    model.apply_limit_overlay(&params.joint_limits)?;
    let mut exec = simulation(&params, &urdf_xml, &model)?;
    *loaded_scene.lock().unwrap() = params.scene_file.clone();
    let dt = params.physics_step;
    let finger_names: Vec<String> = model
        .gripper_joints()
        .iter()
        .map(|j| j.name.clone())
        .collect();

    let cmd_sub = node.subscription::<apm::JointVelocity>("joint_velocity_cmd", qos::command())?;
    let grip_sub = node.subscription::<apm::GripperCommand>("gripper_cmd", qos::command())?;
    let joint_pub =
        node.publisher::<sensor_msgs::JointState>("joint_states", qos::joint_states())?;
    let scene_pub = node.publisher::<apm::Scene>("scene", qos::scene())?;
    let description_pub =
        node.publisher::<std_msgs::String>("robot_description", qos::robot_description())?;
    let clock_pub = node.publisher::<rosgraph_msgs::Clock>("/clock", qos::clock())?;
    node.spawn_background()?;
    description_pub
        .publish(std_msgs::String {
            data: urdf_xml.clone(),
        })
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;

    let shutdown = node.shutdown();
    let changes = node.parameter_changes();
    let wall_start = Instant::now();
    let mut schedule = PublishSchedule::new(params.joint_state_rate, params.scene_rate);
    tracing::info!(
        "simulating {} with scene {} at {:.0} Hz physics{}",
        model.name(),
        params.scene_file,
        1.0 / dt,
        if params.real_time {
            ", real time"
        } else {
            ", as fast as possible"
        }
    );

    // Simulated time of the scenes before the current one: /clock never goes back.
    let mut time_offset = 0.0;
    while !shutdown.requested() {
        let (mut changed, mut scene_set) = (false, false);
        while let Ok(change) = changes.try_recv() {
            changed = true;
            scene_set |= change.name == "scene_file";
        }
        let mut scene_reset = false;
        if changed {
            let current = node.parameters::<SimNodeParams>()?;
            exec.set_watchdog_timeout(current.watchdog_timeout);
            if scene_set && exec.is_commanded() {
                // The check refuses a new file while a command drives the arm; this is
                // the same file set again, or a command that came since the check.
                tracing::warn!(
                    "scene_file set while a command drives the arm: not reset (set it again at rest)"
                );
            } else if scene_set {
                match simulation(&current, &urdf_xml, &model) {
                    Ok(fresh) => {
                        time_offset += exec.time();
                        exec = fresh;
                        // The old world's memory, back to the OS (a soak resets hundreds).
                        arm_planner_runtime::memory::release_free_memory();
                        scene_reset = true;
                        *loaded_scene.lock().unwrap() = current.scene_file.clone();
                        tracing::info!("scene reset to {}", current.scene_file);
                    }
                    Err(e) => tracing::error!(
                        "scene_file {}: {e:#}; the scene stays as it is",
                        current.scene_file
                    ),
                }
            }
        }
        while let Ok(Some((msg, _))) = cmd_sub.take() {
            // Refusals are reported as events, rate-limited.
            let _ = exec.on_joint_velocity(&msg.name, &msg.velocity);
        }
        let mut gripper_acted = false;
        while let Ok(Some((msg, _))) = grip_sub.take() {
            exec.on_gripper(msg.close);
            gripper_acted = true;
        }
        exec.step();
        for event in exec.drain_events() {
            log_event(&event);
        }
        moving.store(exec.is_commanded(), Ordering::Relaxed);
        let t = time_offset + exec.time();
        let stamp = stamp_from_secs(t);
        let due = schedule.due(t, gripper_acted || scene_reset, || {
            exec.gripper_state().holding().is_some()
        });
        if due.joint_state {
            if let Err(e) =
                joint_pub.publish(joint_state_message(&exec, &finger_names, stamp.clone()))
            {
                tracing::warn!("/joint_states: {e:?}");
            }
            let _ = clock_pub.publish(rosgraph_msgs::Clock {
                clock: stamp.clone(),
            });
        }
        if due.scene {
            if let Err(e) = scene_pub.publish(scene_message(&exec, &params.frame_id, stamp)) {
                tracing::warn!("/scene: {e:?}");
            }
        }
        if params.real_time {
            let due = wall_start + Duration::from_secs_f64(t);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
    }
    tracing::info!("sim_node stopping");
    Ok(())
}

/// The arm in the scene of `params.scene_file`, at its initial positions, behind the
/// collision guard if it is on.
fn simulation(params: &SimNodeParams, urdf_xml: &str, model: &RobotModel) -> Result<SimExecutor> {
    let scene = Scene::from_yaml_file(&params.scene_file)?;
    let physics = PhysicsConfig {
        dt: params.physics_step,
        initial_q: params.initial_positions,
        ..PhysicsConfig::default()
    };
    let dt = physics.dt;
    let world = SimWorld::new(urdf_xml, &params.urdf_file, model, &scene, physics)
        .context("building the physics world")?;
    let joint_names = std::array::from_fn(|i| model.arm_joint(i).name.clone());
    let mut exec = SimExecutor::new(world, joint_names, params.watchdog_timeout);
    if let Some(guard) = params.collision_guard(model, &scene, dt)? {
        exec = exec.with_guard(guard);
    }
    Ok(exec)
}

fn log_event(event: &ExecutorEvent) {
    match event {
        ExecutorEvent::CommandRefused { error, suppressed } => {
            tracing::error!("refused /joint_velocity_cmd: {error}; it counts as no command ({suppressed} similar not shown)")
        }
        ExecutorEvent::CommandClamped { joints, suppressed } => {
            tracing::warn!("clamped /joint_velocity_cmd to the velocity limit of {} ({suppressed} similar not shown)", joints.join(", "))
        }
        ExecutorEvent::WatchdogTripped { timeout } => {
            tracing::warn!(
                "no valid /joint_velocity_cmd for {:.0} ms: stopping the arm",
                timeout * 1e3
            )
        }
        ExecutorEvent::Grasp(GraspOutcome::Empty) => tracing::warn!("gripper closed on nothing"),
        ExecutorEvent::Grasp(outcome) => {
            tracing::info!("gripper holds {}", outcome.held_object().unwrap_or("?"))
        }
        ExecutorEvent::Released {
            object_id: Some(id),
        } => tracing::info!("gripper released {id}"),
        ExecutorEvent::Released { object_id: None } => {
            tracing::info!("gripper opened (held nothing)")
        }
        ExecutorEvent::GuardScaled {
            verdict,
            suppressed,
        } => {
            tracing::warn!("collision guard {verdict} ({suppressed} similar not shown)")
        }
    }
}
