//! Actions: the goal, cancel and result services and the feedback and status topics of one
//! ROS 2 action, with rcl_action's default QoS, for a server or a client polled from the
//! node's own loop (the node keeps its goals' bookkeeping itself).

use ros2_client::action::{
    ActionClient, ActionClientQosPolicies, ActionServer, ActionServerQosPolicies, GoalId,
};
use ros2_client::{ActionTypeName, ServiceMapping};
use roslibrust::RosMessageType;

use crate::node::{NodeError, RosNode};
use crate::qos;
use crate::wire::Wire;

/// The server of an action whose goal, result and feedback are the generated `G`, `R`, `F`.
pub type ActionServerOf<G, R, F> = ActionServer<Wire<G>, Wire<R>, Wire<F>>;
/// A client of that action.
pub type ActionClientOf<G, R, F> = ActionClient<Wire<G>, Wire<R>, Wire<F>>;

impl RosNode {
    /// Serves the action `package/action` (e.g. `arm_planner_msgs`, `ExecuteInstruction`)
    /// as `name`, resolved like a topic.
    pub fn action_server<G, R, F>(
        &mut self,
        name: &str,
        package: &str,
        action: &str,
    ) -> Result<ActionServerOf<G, R, F>, NodeError>
    where
        G: RosMessageType,
        R: RosMessageType,
        F: RosMessageType,
    {
        let (action_name, err) = self.endpoint_name("action server", name)?;
        let policies = ActionServerQosPolicies {
            goal_service: qos::services(),
            result_service: qos::services(),
            cancel_service: qos::services(),
            feedback_publisher: qos::action_feedback(),
            status_publisher: qos::action_status(),
        };
        self.ros_mut()
            .create_action_server(
                ServiceMapping::Enhanced,
                &action_name,
                &ActionTypeName::new(package, action),
                policies,
            )
            .map_err(|e| err(format!("{e:?}")))
    }
}

impl RosNode {
    /// A client of the action `package/action` served as `name` (resolved like a topic).
    pub fn action_client<G, R, F>(
        &mut self,
        name: &str,
        package: &str,
        action: &str,
    ) -> Result<ActionClientOf<G, R, F>, NodeError>
    where
        G: RosMessageType,
        R: RosMessageType,
        F: RosMessageType,
    {
        let (action_name, err) = self.endpoint_name("action client", name)?;
        let policies = ActionClientQosPolicies {
            goal_service: qos::services(),
            result_service: qos::services(),
            cancel_service: qos::services(),
            feedback_subscription: qos::action_feedback(),
            status_subscription: qos::action_status(),
        };
        self.ros_mut()
            .create_action_client(
                ServiceMapping::Enhanced,
                &action_name,
                &ActionTypeName::new(package, action),
                policies,
            )
            .map_err(|e| err(format!("{e:?}")))
    }
}

/// A goal id as its 16 bytes.
pub fn goal_bytes(id: &GoalId) -> [u8; 16] {
    *id.uuid.as_bytes()
}

/// The goal id of 16 bytes.
pub fn goal_id(bytes: [u8; 16]) -> GoalId {
    GoalId {
        uuid: uuid::Uuid::from_bytes(bytes),
    }
}
