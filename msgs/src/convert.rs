//! Conversions between the messages and the graph's own types, written once next to the
//! generated types and built on the `.msg` constants: stamps, poses, the scene, the
//! sub-goal kinds, the task states and joint states.

use arm_cell::{ActionType, ObjectKind, Scene, SceneObject, Subgoal, TaskState, UnknownAction};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

use crate::arm_planner_msgs as apm;
use crate::{builtin_interfaces, geometry_msgs, sensor_msgs, std_msgs};

/// A stamp from nanoseconds since the epoch (or since a simulation started).
pub fn stamp_from_nanos(nanos: i64) -> builtin_interfaces::Time {
    builtin_interfaces::Time {
        sec: nanos.div_euclid(1_000_000_000) as i32,
        nanosec: nanos.rem_euclid(1_000_000_000) as u32,
    }
}

/// A stamp from seconds.
pub fn stamp_from_secs(secs: f64) -> builtin_interfaces::Time {
    stamp_from_nanos((secs * 1e9).round() as i64)
}

/// A stamp as seconds.
pub fn stamp_secs(t: &builtin_interfaces::Time) -> f64 {
    t.sec as f64 + t.nanosec as f64 * 1e-9
}

pub fn header(stamp: builtin_interfaces::Time, frame_id: &str) -> std_msgs::Header {
    std_msgs::Header {
        stamp,
        frame_id: frame_id.to_string(),
    }
}

pub fn point_msg(p: &Point3<f64>) -> geometry_msgs::Point {
    geometry_msgs::Point {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

pub fn point(p: &geometry_msgs::Point) -> Point3<f64> {
    Point3::new(p.x, p.y, p.z)
}

pub fn pose_msg(p: &Isometry3<f64>) -> geometry_msgs::Pose {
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

/// The pose a message holds; a zero quaternion (an unset orientation) is the identity.
pub fn pose(p: &geometry_msgs::Pose) -> Isometry3<f64> {
    let o = &p.orientation;
    let q = Quaternion::new(o.w, o.x, o.y, o.z);
    let rotation = if q.norm() > 1e-9 {
        UnitQuaternion::from_quaternion(q)
    } else {
        UnitQuaternion::identity()
    };
    Isometry3::from_parts(
        Translation3::new(p.position.x, p.position.y, p.position.z),
        rotation,
    )
}

/// One scene object at `pose` (sim_node publishes where physics has moved it).
pub fn scene_object_msg(object: &SceneObject, pose: &Isometry3<f64>) -> apm::SceneObject {
    apm::SceneObject {
        id: object.id.clone(),
        kind: object_kind_str(object.kind).to_string(),
        color: object.color.clone(),
        pose: pose_msg(pose),
        size: geometry_msgs::Vector3 {
            x: object.size[0],
            y: object.size[1],
            z: object.size[2],
        },
    }
}

/// The scene with every object at its own pose.
pub fn scene_msg(scene: &Scene, header: std_msgs::Header) -> apm::Scene {
    apm::Scene {
        header,
        objects: scene
            .objects
            .iter()
            .map(|o| scene_object_msg(o, &o.pose()))
            .collect(),
    }
}

/// The scene a message describes, as the planners see it: colours in their canonical
/// spelling, each object's rotation about z as its yaw, objects of unknown kinds left out
/// (a newer publisher's kinds must not stop planning with the known ones). Not validated:
/// the caller checks it ([`Scene::validate`]).
pub fn scene(msg: &apm::Scene) -> Scene {
    let objects = msg
        .objects
        .iter()
        .filter_map(|o| {
            let kind = object_kind(&o.kind)?;
            let pose = pose(&o.pose);
            let p = pose.translation.vector;
            Some(
                SceneObject::new(
                    o.id.clone(),
                    kind,
                    &o.color,
                    [p.x, p.y, p.z],
                    [o.size.x, o.size.y, o.size.z],
                )
                .with_yaw(pose.rotation.euler_angles().2),
            )
        })
        .collect();
    Scene::new(objects)
}

/// `SceneObject.kind` for a kind.
pub fn object_kind_str(kind: ObjectKind) -> &'static str {
    match kind {
        ObjectKind::Block => apm::SceneObject::KIND_BLOCK,
        ObjectKind::Bin => apm::SceneObject::KIND_BIN,
        ObjectKind::Obstacle => apm::SceneObject::KIND_OBSTACLE,
        ObjectKind::Table => apm::SceneObject::KIND_TABLE,
    }
}

/// The kind `SceneObject.kind` names, if it is one.
pub fn object_kind(s: &str) -> Option<ObjectKind> {
    ObjectKind::ALL
        .into_iter()
        .find(|k| object_kind_str(*k) == s.trim().to_ascii_lowercase())
}

/// `Subgoal.action_type` for a kind of sub-goal.
pub fn action_type_str(action: ActionType) -> &'static str {
    match action {
        ActionType::MoveCart => apm::Subgoal::MOVE_CART,
        ActionType::CloseGripper => apm::Subgoal::CLOSE_GRIPPER,
        ActionType::OpenGripper => apm::Subgoal::OPEN_GRIPPER,
        ActionType::MoveHome => apm::Subgoal::MOVE_HOME,
    }
}

/// The kind of sub-goal `Subgoal.action_type` names.
pub fn action_type(s: &str) -> Result<ActionType, UnknownAction> {
    ActionType::ALL
        .into_iter()
        .find(|a| action_type_str(*a) == s)
        .ok_or_else(|| UnknownAction(s.to_owned()))
}

/// A sub-goal, field for field.
pub fn subgoal_msg(s: &Subgoal) -> apm::Subgoal {
    apm::Subgoal {
        action_type: action_type_str(s.action_type).to_string(),
        target_description: s.target_description.clone(),
        position: geometry_msgs::Point {
            x: s.position[0],
            y: s.position[1],
            z: s.position[2],
        },
        tolerance: s.tolerance,
        speed_scale: s.speed_scale,
    }
}

/// The sub-goal a message holds, if its action type is one.
pub fn subgoal(m: &apm::Subgoal) -> Result<Subgoal, UnknownAction> {
    Ok(Subgoal {
        action_type: action_type(&m.action_type)?,
        target_description: m.target_description.clone(),
        position: [m.position.x, m.position.y, m.position.z],
        tolerance: m.tolerance,
        speed_scale: m.speed_scale,
    })
}

/// The /subgoals message of a plan; `planner` names what made it.
pub fn subgoal_array(
    header: std_msgs::Header,
    task_id: &str,
    instruction: &str,
    planner: &str,
    subgoals: &[Subgoal],
) -> apm::SubgoalArray {
    apm::SubgoalArray {
        header,
        task_id: task_id.to_string(),
        instruction: instruction.to_string(),
        planner: planner.to_string(),
        subgoals: subgoals.iter().map(subgoal_msg).collect(),
    }
}

/// `TaskStatus.state` for a state.
pub fn task_state_code(state: TaskState) -> u8 {
    match state {
        TaskState::Planning => apm::TaskStatus::PLANNING,
        TaskState::Executing => apm::TaskStatus::EXECUTING,
        TaskState::Succeeded => apm::TaskStatus::SUCCEEDED,
        TaskState::Failed => apm::TaskStatus::FAILED,
        TaskState::Cancelled => apm::TaskStatus::CANCELLED,
    }
}

/// The state `TaskStatus.state` holds, if it is one.
pub fn task_state(code: u8) -> Option<TaskState> {
    TaskState::ALL
        .into_iter()
        .find(|s| task_state_code(*s) == code)
}

/// The name of a `TaskStatus.state` value ("SUCCEEDED"), or the number for an unknown one.
pub fn task_state_name(code: u8) -> String {
    task_state(code).map_or_else(|| format!("state {code}"), |s| s.as_str().to_string())
}

/// A task status with no progress figures.
pub fn task_status(
    header: std_msgs::Header,
    task_id: &str,
    state: TaskState,
    total_subgoals: u32,
    message: String,
) -> apm::TaskStatus {
    apm::TaskStatus {
        header,
        task_id: task_id.to_string(),
        state: task_state_code(state),
        current_subgoal: 0,
        total_subgoals,
        message,
        path_length: 0.0,
        elapsed: 0.0,
        tool_position: geometry_msgs::Point::default(),
    }
}

/// /joint_states: the arm joints with their positions and velocities, then the finger
/// joints (positions only; their velocity reads 0).
pub fn joint_state_msg(
    header: std_msgs::Header,
    arm: (&[String], &[f64], &[f64]),
    fingers: (&[String], &[f64]),
) -> sensor_msgs::JointState {
    let (names, position, velocity) = arm;
    let (finger_names, finger_positions) = fingers;
    sensor_msgs::JointState {
        header,
        name: names.iter().chain(finger_names).cloned().collect(),
        position: position.iter().chain(finger_positions).copied().collect(),
        velocity: velocity
            .iter()
            .copied()
            .chain(std::iter::repeat_n(0.0, finger_names.len()))
            .collect(),
        effort: vec![],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vocabulary_matches_the_msg_constants_both_ways() {
        for a in ActionType::ALL {
            assert_eq!(action_type_str(a), a.as_str(), "{a:?}");
            assert_eq!(action_type(action_type_str(a)), Ok(a));
        }
        assert!(action_type("fly").is_err());
        for s in TaskState::ALL {
            assert_eq!(task_state(task_state_code(s)), Some(s));
            assert_eq!(task_state_name(task_state_code(s)), s.as_str());
        }
        assert_eq!(task_state(99), None);
        assert_eq!(task_state_name(99), "state 99");
        for k in ObjectKind::ALL {
            assert_eq!(object_kind_str(k), k.as_str());
            assert_eq!(object_kind(object_kind_str(k)), Some(k));
        }
    }

    #[test]
    fn a_scene_survives_the_message_with_yaw_and_canonical_colours() {
        let scene = Scene::new(vec![
            SceneObject::new("b", ObjectKind::Block, "red", [0.4, 0.1, 0.02], [0.04; 3])
                .with_yaw(0.3),
            SceneObject {
                color: "grey".into(),
                ..SceneObject::new(
                    "t",
                    ObjectKind::Table,
                    "",
                    [0.35, 0.0, -0.025],
                    [1.2, 1.4, 0.05],
                )
            },
        ]);
        let back = super::scene(&scene_msg(
            &scene,
            header(stamp_from_secs(1.5), "base_link"),
        ));
        assert_eq!(back.objects.len(), 2);
        assert!((back.objects[0].yaw - 0.3).abs() < 1e-12);
        assert_eq!(back.objects[0].position, [0.4, 0.1, 0.02]);
        assert_eq!(back.objects[1].color, "gray");
    }

    #[test]
    fn a_subgoal_survives_the_message() {
        let s = Subgoal::move_cart("above red block", [0.45, -0.15, 0.2]).with_speed(0.8);
        assert_eq!(subgoal(&subgoal_msg(&s)), Ok(s));
        let mut m = subgoal_msg(&Subgoal::move_home());
        m.action_type = "fly".into();
        assert!(subgoal(&m).is_err());
    }

    #[test]
    fn objects_of_unknown_kinds_are_left_out() {
        let mut msg = scene_msg(&Scene::default(), std_msgs::Header::default());
        msg.objects.push(apm::SceneObject {
            id: "s".into(),
            kind: "shelf".into(),
            ..Default::default()
        });
        assert!(scene(&msg).objects.is_empty());
    }

    #[test]
    fn stamps_split_seconds_and_nanoseconds() {
        let t = stamp_from_nanos(1_500_000_001);
        assert_eq!((t.sec, t.nanosec), (1, 500_000_001));
        let t = stamp_from_nanos(-1);
        assert_eq!((t.sec, t.nanosec), (-1, 999_999_999));
        assert!((stamp_secs(&stamp_from_secs(2.25)) - 2.25).abs() < 1e-9);
    }
}
