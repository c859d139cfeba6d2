//! The `/execute_instruction` action's messages, made from what the goal book knows: a
//! task's /task_status as progress and feedback, its end as the result (with the block it
//! moved, read from /scene), and the goals' states as the status array.

use arm_cell::Scene;
use arm_planner_msgs::arm_planner_msgs as apm;
use arm_planner_msgs::convert;
use arm_planner_runtime::action::goal_id;
use arm_planner_runtime::ros2_client::action::{GoalInfo, GoalStatusEnum};
use arm_planner_runtime::ros2_client::action_msgs::{GoalStatus, GoalStatusArray};
use arm_planner_runtime::ros2_client::builtin_interfaces::Time;

use crate::goals::{moved_block, GoalState, GoalUuid, TaskProgress};

/// A /task_status as a goal's progress; none for an unknown state.
pub fn progress(st: &apm::TaskStatus) -> Option<TaskProgress> {
    Some(TaskProgress {
        state: convert::task_state(st.state)?,
        current_subgoal: st.current_subgoal,
        total_subgoals: st.total_subgoals,
        message: st.message.clone(),
        tool_position: convert::point(&st.tool_position).into(),
        path_length: st.path_length,
        elapsed: st.elapsed,
    })
}

pub fn feedback(task_id: &str, p: &TaskProgress) -> apm::ExecuteInstructionFeedback {
    apm::ExecuteInstructionFeedback {
        task_id: task_id.to_string(),
        state: convert::task_state_code(p.state),
        current_subgoal: p.current_subgoal,
        total_subgoals: p.total_subgoals,
        message: p.message.clone(),
        tool_position: convert::point_msg(&p.tool_position.into()),
        path_length: p.path_length,
        elapsed: p.elapsed,
    }
}

/// The goal's result: how its task ended, and where the block it moved is now (`before`:
/// the scene when the goal was accepted, `after`: the latest).
pub fn result(
    task_id: &str,
    end: &TaskProgress,
    before: Option<&Scene>,
    after: Option<&Scene>,
) -> apm::ExecuteInstructionResult {
    let mut result = apm::ExecuteInstructionResult {
        state: convert::task_state_code(end.state),
        task_id: task_id.to_string(),
        message: end.message.clone(),
        path_length: end.path_length,
        execution_time: end.elapsed,
        ..Default::default()
    };
    if let Some(moved) = before.zip(after).and_then(|(b, a)| moved_block(b, a)) {
        result.object_id = moved.block.id.clone();
        result.object_pose = convert::pose_msg(&moved.block.pose());
        result.object_in = moved.bin.map(|b| b.id.clone()).unwrap_or_default();
    }
    result
}

/// action_msgs/GoalStatus's code as ros2-client has it (0 and unknown codes: UNKNOWN).
pub fn goal_status(code: i8) -> GoalStatusEnum {
    match code {
        1 => GoalStatusEnum::Accepted,
        2 => GoalStatusEnum::Executing,
        3 => GoalStatusEnum::Canceling,
        4 => GoalStatusEnum::Succeeded,
        5 => GoalStatusEnum::Canceled,
        6 => GoalStatusEnum::Aborted,
        _ => GoalStatusEnum::Unknown,
    }
}

/// Every goal's state, for the action's status topic.
pub fn status_array(list: &[(GoalUuid, i64, GoalState)]) -> GoalStatusArray {
    GoalStatusArray {
        status_list: list
            .iter()
            .map(|(uuid, stamp, state)| GoalStatus {
                goal_info: GoalInfo {
                    goal_id: goal_id(*uuid),
                    stamp: Time::from_nanos(*stamp),
                },
                status: goal_status(*state as i8),
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arm_cell::TaskState;

    #[test]
    fn a_status_becomes_feedback_and_its_end_a_result_naming_the_block_and_its_bin() {
        let status = apm::TaskStatus {
            tool_position: convert::point_msg(&[0.4, 0.1, 0.2].into()),
            current_subgoal: 3,
            path_length: 0.7,
            elapsed: 4.5,
            ..convert::task_status(
                Default::default(),
                "task-1",
                TaskState::Succeeded,
                9,
                "done".into(),
            )
        };
        let end = progress(&status).unwrap();
        let fb = feedback("task-1", &end);
        assert_eq!((fb.current_subgoal, fb.total_subgoals), (3, 9));
        assert_eq!(fb.tool_position.y, 0.1);

        let (before, after, id, bin) = crate::goals::tests::a_block_moved_into_a_bin();
        let r = result("task-1", &end, Some(&before), Some(&after));
        assert_eq!(r.state, apm::TaskStatus::SUCCEEDED);
        assert_eq!((r.path_length, r.execution_time), (0.7, 4.5));
        assert_eq!(
            (r.object_id.as_str(), r.object_in.as_str()),
            (id.as_str(), bin.id.as_str())
        );
        assert_eq!(r.object_pose.position.x, bin.position[0]);
        let unmoved = result("task-1", &end, Some(&before), Some(&before));
        assert_eq!(unmoved.object_id, "", "no block moved: none named");
    }

    #[test]
    fn goal_states_keep_their_action_msgs_codes() {
        for state in [
            GoalState::Accepted,
            GoalState::Executing,
            GoalState::Canceling,
            GoalState::Succeeded,
            GoalState::Canceled,
            GoalState::Aborted,
        ] {
            assert_eq!(goal_status(state as i8) as i8, state as i8);
        }
        assert_eq!(goal_status(0), GoalStatusEnum::Unknown);
    }
}
