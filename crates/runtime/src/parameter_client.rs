//! Another node's parameters, set through its standard `~/set_parameters` service, as
//! rclpy's parameter client and `ros2 param set` do: the node's own checks decide, and a
//! refusal comes back with its reason.

use std::time::{Duration, Instant};

use futures::FutureExt as _;
use ros2_client::{
    parameters::raw,
    rcl_interfaces::{SetParametersRequest, SetParametersResponse},
    Client, Name, ServiceMapping, ServiceTypeName,
};

use crate::node::{NodeError, RosNode};
use crate::parameter_services::to_raw;
use crate::parameters::ParamValue;
use crate::qos;

/// Why a remote parameter change did not happen.
#[derive(Debug, thiserror::Error)]
pub enum ParameterClientError {
    #[error("no {service} service answered within {timeout:?}")]
    NoServer { service: String, timeout: Duration },
    #[error("{service}: {reason}")]
    Call { service: String, reason: String },
    #[error("{node} refused {name} := {value}: {reason}")]
    Refused {
        node: String,
        name: String,
        value: String,
        reason: String,
    },
}

/// A client of one node's `~/set_parameters`.
pub struct ParameterClient {
    client: Client<SetParametersRequest, SetParametersResponse>,
    node: String,
    service: String,
}

impl RosNode {
    /// A client for the parameters of the node `node_fqn` (`/name` or `/ns/name`).
    pub fn parameter_client(&mut self, node_fqn: &str) -> Result<ParameterClient, NodeError> {
        let service = format!("{}/set_parameters", node_fqn.trim_end_matches('/'));
        let err = |reason: String| NodeError::Endpoint {
            kind: "parameter client",
            topic: service.clone(),
            reason,
        };
        let name = Name::parse(&service).map_err(|e| err(format!("{e:?}")))?;
        let client = self
            .ros_mut()
            .create_client(
                ServiceMapping::Enhanced,
                &name,
                &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
                qos::services(),
                qos::services(),
            )
            .map_err(|e| err(format!("{e:?}")))?;
        Ok(ParameterClient {
            client,
            node: node_fqn.to_string(),
            service,
        })
    }

    /// Sets `name` to `value` on the client's node, waiting at most `timeout` for its
    /// service and its answer. Needs [`RosNode::spawn_background`].
    pub fn set_remote_parameter(
        &self,
        client: &ParameterClient,
        name: &str,
        value: ParamValue,
        timeout: Duration,
    ) -> Result<(), ParameterClientError> {
        let start = Instant::now();
        if !self.wait_for_server(&client.client, timeout) {
            return Err(ParameterClientError::NoServer {
                service: client.service.clone(),
                timeout,
            });
        }
        let request = SetParametersRequest {
            parameter: vec![raw::Parameter {
                name: name.to_string(),
                value: to_raw(&value),
            }],
        };
        let left = timeout.saturating_sub(start.elapsed());
        let call = |reason: String| ParameterClientError::Call {
            service: client.service.clone(),
            reason,
        };
        let response = smol::block_on(async {
            futures::select_biased! {
                r = client.client.async_call_service(request).fuse() => r.map_err(|e| call(format!("{e:?}"))),
                _ = smol::Timer::after(left).fuse() => Err(call(format!("no answer within {timeout:?}"))),
            }
        })?;
        match response.results.first() {
            Some(r) if r.successful => Ok(()),
            Some(r) => Err(ParameterClientError::Refused {
                node: client.node.clone(),
                name: name.to_string(),
                value: value.to_string(),
                reason: r.reason.clone(),
            }),
            None => Err(call("an answer without a result".into())),
        }
    }
}
