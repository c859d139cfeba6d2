//! Service servers: a `std_srvs/srv/Trigger` or any other generated service type, served
//! under a resolved name with the services' QoS, polled from the node's own loop.

use ros2_client::{Name, Server, ServiceMapping, ServiceTypeName};
use roslibrust::RosServiceType;

use crate::node::{NodeError, RosNode};
use crate::qos;
use crate::wire::Wire;

/// A server of service `S`, its request and response as generated.
pub type ServiceServer<S> =
    Server<Wire<<S as RosServiceType>::Request>, Wire<<S as RosServiceType>::Response>>;

impl RosNode {
    /// Serves `S` as `name` (resolved like a topic: namespace, `~`, remaps).
    pub fn service_server<S: RosServiceType>(
        &mut self,
        name: &str,
    ) -> Result<ServiceServer<S>, NodeError> {
        let full = self.resolve(name)?;
        let err = |reason: String| NodeError::Endpoint {
            kind: "service server",
            topic: full.clone(),
            reason,
        };
        let (pkg, ty) = split_type(S::ROS_SERVICE_NAME);
        let service_name = Name::parse(&full).map_err(|e| err(format!("{e:?}")))?;
        self.node
            .create_server(
                ServiceMapping::Enhanced,
                &service_name,
                &ServiceTypeName::new(pkg, ty),
                qos::services(),
                qos::services(),
            )
            .map_err(|e| err(format!("{e:?}")))
    }
}

/// `pkg/Type` as its two parts.
pub(crate) fn split_type(name: &str) -> (&str, &str) {
    name.split_once('/').unwrap_or(("", name))
}
