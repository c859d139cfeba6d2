//! Conversions between the planner's types and `arm_planner_msgs`, shared by the node and the
//! latency benchmark so that the benchmark measures the code the node runs.

use arm_planner_msgs::{arm_planner_msgs as apm, geometry_msgs, std_msgs};

use crate::plan::Plan;
use crate::scene_view::{ObjectKind, SceneObjectView, SceneView};

/// The planner's view of an arm_planner_msgs/Scene; objects of unknown kind are skipped.
pub fn scene_view(msg: &apm::Scene) -> SceneView {
    let objects = msg
        .objects
        .iter()
        .filter_map(|o| {
            let kind: ObjectKind = o.kind.parse().ok()?;
            let p = &o.pose.position;
            Some(SceneObjectView::new(
                o.id.clone(),
                kind,
                o.color.clone(),
                [p.x, p.y, p.z],
                [o.size.x, o.size.y, o.size.z],
            ))
        })
        .collect();
    SceneView::new(objects)
}

/// The sub-goals of a plan as arm_planner_msgs/Subgoal, field for field.
pub fn subgoals_msg(plan: &Plan) -> Vec<apm::Subgoal> {
    plan.subgoals
        .iter()
        .map(|s| apm::Subgoal {
            action_type: s.action_type.as_str().to_string(),
            target_description: s.target_description.clone(),
            position: geometry_msgs::Point {
                x: s.position[0],
                y: s.position[1],
                z: s.position[2],
            },
            tolerance: s.tolerance,
            speed_scale: s.speed_scale,
        })
        .collect()
}

/// The /subgoals message for a plan; `planner` names the backend that made it.
pub fn subgoal_array(
    header: std_msgs::Header,
    task_id: &str,
    instruction: &str,
    planner: &str,
    plan: &Plan,
) -> apm::SubgoalArray {
    apm::SubgoalArray {
        header,
        task_id: task_id.to_string(),
        instruction: instruction.to_string(),
        planner: planner.to_string(),
        subgoals: subgoals_msg(plan),
    }
}
