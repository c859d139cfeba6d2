//! Services: a `std_srvs/srv/Trigger` or any other generated service type, served or called
//! under a resolved name with the services' QoS, polled from the node's own loop.

use std::time::Duration;

use futures::FutureExt;
use ros2_client::{Client, Message, Server, ServiceMapping, ServiceTypeName};
use roslibrust::RosServiceType;

use crate::node::{NodeError, RosNode};
use crate::qos;
use crate::wire::Wire;

/// A server of service `S`, its request and response as generated.
pub type ServiceServer<S> =
    Server<Wire<<S as RosServiceType>::Request>, Wire<<S as RosServiceType>::Response>>;

/// A client of service `S`.
pub type ServiceClient<S> =
    Client<Wire<<S as RosServiceType>::Request>, Wire<<S as RosServiceType>::Response>>;

impl RosNode {
    /// A client of `S` served as `name` (resolved like a topic).
    pub fn service_client<S: RosServiceType>(
        &mut self,
        name: &str,
    ) -> Result<ServiceClient<S>, NodeError> {
        let (service_name, err) = self.endpoint_name("service client", name)?;
        let (pkg, ty) = split_type(S::ROS_SERVICE_NAME);
        self.ros_mut()
            .create_client(
                ServiceMapping::Enhanced,
                &service_name,
                &ServiceTypeName::new(pkg, ty),
                qos::services(),
                qos::services(),
            )
            .map_err(|e| err(format!("{e:?}")))
    }

    /// Waits at most `timeout` until a server of `client` is matched both ways: a request
    /// written before that is lost. A zero timeout only looks. Needs
    /// [`RosNode::spawn_background`] (the match events).
    pub fn wait_for_server<Req, Resp>(&self, client: &Client<Req, Resp>, timeout: Duration) -> bool
    where
        Req: Message + Clone + 'static,
        Resp: Message + 'static,
    {
        smol::block_on(async {
            // Biased: a server matched already wins over a timer that is due at once.
            futures::select_biased! {
                () = client.wait_for_service(self.ros()).fuse() => true,
                _ = smol::Timer::after(timeout).fuse() => false,
            }
        })
    }

    /// Serves `S` as `name` (resolved like a topic: namespace, `~`, remaps).
    pub fn service_server<S: RosServiceType>(
        &mut self,
        name: &str,
    ) -> Result<ServiceServer<S>, NodeError> {
        let (service_name, err) = self.endpoint_name("service server", name)?;
        let (pkg, ty) = split_type(S::ROS_SERVICE_NAME);
        self.ros_mut()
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
