//! sim_node: the GBT-C5A in rapier physics, with the topics of the real arm's bridge.
//!
//! Subscribes /joint_velocity_cmd and /gripper_cmd; publishes /joint_states, /scene,
//! /robot_description and /clock. All logic is in the library ([`SimExecutor`]).

use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use arm_planner_msgs::{
    arm_planner_msgs as apm, builtin_interfaces, geometry_msgs, rosgraph_msgs, sensor_msgs,
    std_msgs,
};
use arm_planner_runtime::{qos, stamp_from_nanos, ParamSpec, RosNode};
use nalgebra::Isometry3;
use sim_node::{
    default_scene_path, default_urdf_path, ExecutorEvent, GraspOutcome, JointLimitsOverride,
    PhysicsConfig, RobotModel, Scene, SimExecutor, SimWorld, ARM_DOF, BASE_LINK, HOME, TCP_LINK,
};

const LIMIT_FIELDS: [&str; 4] = ["lower", "upper", "velocity", "effort"];

fn specs(model: &RobotModel) -> Vec<ParamSpec> {
    let mut specs = vec![
        ParamSpec::new(
            "urdf_file",
            default_urdf_path().display().to_string(),
            "URDF of the arm",
        )
        .read_only(),
        ParamSpec::new(
            "scene_file",
            default_scene_path().display().to_string(),
            "Scene YAML (table, blocks, bins, obstacles)",
        )
        .read_only(),
        ParamSpec::new("physics_step", 1.0 / 240.0, "Physics time step (s)")
            .read_only()
            .range(1e-4, 0.05),
        ParamSpec::new(
            "real_time",
            true,
            "Pace the physics to the wall clock (false: as fast as possible)",
        )
        .read_only(),
        ParamSpec::new(
            "joint_state_rate",
            100.0,
            "Rate of /joint_states and /clock (Hz)",
        )
        .read_only()
        .range(1.0, 1000.0),
        ParamSpec::new(
            "scene_rate",
            1.0,
            "Rate of /scene when nothing moves (Hz); it is also sent on grasp and release, and at joint_state_rate while a block is carried",
        )
        .read_only()
        .range(0.1, 100.0),
        ParamSpec::new(
            "watchdog_timeout",
            0.1,
            "Stop the arm when no valid command came for this long (s)",
        )
        .range(0.01, 2.0),
        ParamSpec::new(
            "initial_positions",
            HOME.to_vec(),
            "Arm joint positions at start (rad)",
        )
        .read_only(),
        ParamSpec::new("frame_id", BASE_LINK, "Frame of /scene").read_only(),
    ];
    // Limits default to the URDF's; other public sources differ, so they stay parameters.
    for joint in model.arm_joints() {
        let l = joint.limits;
        for (field, value) in LIMIT_FIELDS
            .iter()
            .zip([l.lower, l.upper, l.velocity, l.effort])
        {
            specs.push(
                ParamSpec::new(
                    &format!("joint_limits.{}.{field}", joint.name),
                    value,
                    "Joint limit (rad, rad/s, N·m); default from the URDF",
                )
                .read_only(),
            );
        }
    }
    specs
}

fn load_model(path: &str) -> Result<(String, RobotModel)> {
    let xml = std::fs::read_to_string(path).with_context(|| format!("reading URDF {path}"))?;
    let model = RobotModel::from_urdf_str(&xml, path, BASE_LINK, TCP_LINK)?;
    Ok((xml, model))
}

fn main() -> Result<()> {
    // The URDF's limits are the parameters' defaults, so read it before declaring them.
    let args = arm_planner_runtime::RosArgs::parse(std::env::args())?;
    arm_planner_runtime::logging::init(args.log_level, args.stdout_logs.unwrap_or(true));
    let urdf_override = args
        .params
        .iter()
        .rev()
        .find(|(_, k, _)| k == "urdf_file")
        .and_then(|(_, _, v)| v.as_str().map(String::from));
    let (_, default_model) =
        load_model(&urdf_override.unwrap_or_else(|| default_urdf_path().display().to_string()))?;
    let config = arm_planner_runtime::NodeConfig::new("sim_node", specs(&default_model), args)?;
    let mut node = RosNode::start(config)?;

    let urdf_path: String = node.param("urdf_file")?;
    let (urdf_xml, mut model) = load_model(&urdf_path)?;
    for i in 0..ARM_DOF {
        let name = model.arm_joint(i).name.clone();
        let get = |f: &str| node.param::<f64>(&format!("joint_limits.{name}.{f}"));
        let change = JointLimitsOverride {
            lower: Some(get("lower")?),
            upper: Some(get("upper")?),
            velocity: Some(get("velocity")?),
            effort: Some(get("effort")?),
        };
        model.override_joint_limits(&name, &change)?;
    }
    let scene_path: String = node.param("scene_file")?;
    let scene = Scene::from_yaml_file(&scene_path)?;
    let initial: Vec<f64> = node.param("initial_positions")?;
    let initial_q: [f64; ARM_DOF] = initial.as_slice().try_into().map_err(|_| {
        anyhow::anyhow!(
            "initial_positions needs {ARM_DOF} values, got {}",
            initial.len()
        )
    })?;
    let physics = PhysicsConfig {
        dt: node.param("physics_step")?,
        initial_q,
        ..PhysicsConfig::default()
    };
    let dt = physics.dt;
    let world = SimWorld::new(&urdf_xml, &urdf_path, &model, &scene, physics)
        .context("building the physics world")?;
    let joint_names: [String; ARM_DOF] = std::array::from_fn(|i| model.arm_joint(i).name.clone());
    let finger_names: Vec<String> = model
        .gripper_joints()
        .iter()
        .map(|j| j.name.clone())
        .collect();
    let mut exec = SimExecutor::new(world, joint_names.clone(), node.param("watchdog_timeout")?);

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
        .publish(std_msgs::String { data: urdf_xml })
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;

    let real_time: bool = node.param("real_time")?;
    let state_period = 1.0 / node.param::<f64>("joint_state_rate")?;
    let scene_period = 1.0 / node.param::<f64>("scene_rate")?;
    let frame_id: String = node.param("frame_id")?;
    let shutdown = node.shutdown();
    let changes = node.parameter_changes();
    let wall_start = Instant::now();
    let (mut next_state, mut next_scene, mut next_carry) = (0.0, 0.0, 0.0);
    let mut all_names: Vec<String> = joint_names.to_vec();
    all_names.extend(finger_names.iter().cloned());
    tracing::info!(
        "simulating {} with scene {scene_path} at {:.0} Hz physics{}",
        model.name(),
        1.0 / dt,
        if real_time {
            ", real time"
        } else {
            ", as fast as possible"
        }
    );

    while !shutdown.requested() {
        while let Ok(change) = changes.try_recv() {
            if change.name == "watchdog_timeout" {
                exec.set_watchdog_timeout(node.param("watchdog_timeout")?);
            }
        }
        while let Ok(Some((msg, _))) = cmd_sub.take() {
            // Refusals are reported as events, rate-limited.
            let _ = exec.on_joint_velocity(&msg.name, &msg.velocity);
        }
        let mut scene_changed = false;
        while let Ok(Some((msg, _))) = grip_sub.take() {
            exec.on_gripper(msg.close);
            scene_changed = true;
        }
        exec.step();
        for event in exec.drain_events() {
            log_event(&event);
        }
        let t = exec.time();
        let stamp = stamp_from_nanos((t * 1e9) as i64);
        if t + 1e-9 >= next_state {
            next_state += state_period;
            let w = exec.world();
            let mut position = w.joint_positions().to_vec();
            let mut velocity = w.joint_velocities().to_vec();
            position.extend(w.finger_positions());
            velocity.extend(std::iter::repeat_n(0.0, finger_names.len()));
            let header = std_msgs::Header {
                stamp: stamp.clone(),
                frame_id: String::new(),
            };
            let msg = sensor_msgs::JointState {
                header,
                name: all_names.clone(),
                position,
                velocity,
                effort: vec![],
            };
            if let Err(e) = joint_pub.publish(msg) {
                tracing::warn!("/joint_states: {e:?}");
            }
            let _ = clock_pub.publish(rosgraph_msgs::Clock {
                clock: stamp.clone(),
            });
        }
        // A carried block moves with the arm: follow it at the joint-state rate (checked at
        // that rate, not every physics step: gripper_state() clones the held block's id).
        let mut carrying = false;
        if t + 1e-9 >= next_carry {
            next_carry = t + state_period;
            carrying = exec.gripper_state().holding().is_some();
        }
        if scene_changed || t + 1e-9 >= next_scene || carrying {
            if t + 1e-9 >= next_scene {
                next_scene += scene_period;
            }
            let msg = scene_message(&exec, &frame_id, stamp);
            if let Err(e) = scene_pub.publish(msg) {
                tracing::warn!("/scene: {e:?}");
            }
        }
        if real_time {
            let due = wall_start + Duration::from_secs_f64(t);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
    }
    tracing::info!("sim_node stopping");
    Ok(())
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
    }
}

fn scene_message(
    exec: &SimExecutor,
    frame_id: &str,
    stamp: builtin_interfaces::Time,
) -> apm::Scene {
    let w = exec.world();
    let objects = w
        .object_specs()
        .map(|spec| {
            let pose = w.object_pose(&spec.id).unwrap_or_else(|| spec.pose());
            apm::SceneObject {
                id: spec.id.clone(),
                kind: spec.kind.as_str().to_string(),
                color: spec.color.clone(),
                pose: pose_msg(&pose),
                size: geometry_msgs::Vector3 {
                    x: spec.size[0],
                    y: spec.size[1],
                    z: spec.size[2],
                },
            }
        })
        .collect();
    apm::Scene {
        header: std_msgs::Header {
            stamp,
            frame_id: frame_id.to_string(),
        },
        objects,
    }
}

fn pose_msg(p: &Isometry3<f64>) -> geometry_msgs::Pose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    geometry_msgs::Pose {
        position: geometry_msgs::Point {
            x: t.x,
            y: t.y,
            z: t.z,
        },
        orientation: geometry_msgs::Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        },
    }
}
