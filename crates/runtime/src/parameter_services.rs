//! The six standard parameter services (`~/list_parameters`, `~/get_parameters`,
//! `~/get_parameter_types`, `~/set_parameters`, `~/set_parameters_atomically`,
//! `~/describe_parameters`), served from our [`ParameterSet`] so that descriptions,
//! read-only flags and ranges reach `ros2 param` and rclpy's parameter client.
//! (ros2-client's own services answer "description missing, not implemented".) Every
//! accepted change is announced on /parameter_events as an `rcl_interfaces/ParameterEvent`,
//! as rclcpp does.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use futures::StreamExt;
use ros2_client::{
    parameters::raw,
    rcl_interfaces::{
        DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
        GetParameterTypesResponse, GetParametersRequest, GetParametersResponse,
        ListParametersRequest, ListParametersResponse, ListParametersResult,
        SetParametersAtomicallyResponse, SetParametersRequest, SetParametersResponse,
    },
    request_id::RmwRequestId,
    service::RESPONSE_MATCH_TIMEOUT,
    Name, Node, Publisher, Server, ServiceMapping, ServiceTypeName,
};

use crate::parameters::{ParamError, ParamType, ParamValue, ParameterSet};
use crate::qos;

/// Answers once the requester's response reader is matched (or after
/// `RESPONSE_MATCH_TIMEOUT`): a response written before that is lost, and a client's first
/// request can come before this node has processed the discovery of its reader.
/// ros2-client's `send_response` waits so but blocks; this runs on the executor that also
/// runs the spinner that records the match, so it waits on a timer.
async fn respond<Req, Resp>(server: &Server<Req, Resp>, id: RmwRequestId, response: Resp)
where
    Req: ros2_client::Message + 'static,
    Resp: ros2_client::Message + 'static,
{
    let start = Instant::now();
    while !server.is_requester_matched(&id) {
        if start.elapsed() >= RESPONSE_MATCH_TIMEOUT {
            tracing::warn!(
                "a parameter service's requester is not matched after {RESPONSE_MATCH_TIMEOUT:?}; \
                 the response may be lost"
            );
            break;
        }
        smol::Timer::after(Duration::from_millis(1)).await;
    }
    if start.elapsed() > Duration::from_millis(1) {
        tracing::debug!(
            "a parameter service waited {:?} for its requester to be matched",
            start.elapsed()
        );
    }
    if let Err(e) = server.async_send_response(id, response).await {
        tracing::warn!("a parameter service's response was not sent: {e:?}");
    }
}

/// A change accepted through the services, for the node to act on.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterChange {
    pub name: String,
    pub value: ParamValue,
}

type SetAtomicallyRequest = SetParametersRequest;

pub struct ParameterServices {
    list: Server<ListParametersRequest, ListParametersResponse>,
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetAtomicallyRequest, SetParametersAtomicallyResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    params: Arc<Mutex<ParameterSet>>,
    changes: smol::channel::Sender<ParameterChange>,
    events: Arc<Publisher<raw::ParameterEvent>>,
    /// The node's fully qualified name, as ParameterEvent.node carries it.
    node_name: String,
}

#[derive(Debug, thiserror::Error)]
#[error("cannot create parameter service {service}: {reason}")]
pub struct ServiceError {
    service: String,
    reason: String,
}

impl ParameterServices {
    pub fn new(
        node: &mut Node,
        params: Arc<Mutex<ParameterSet>>,
        changes: smol::channel::Sender<ParameterChange>,
    ) -> Result<Self, ServiceError> {
        let fqn = node.fully_qualified_name();
        macro_rules! server {
            ($name:literal, $ty:literal) => {
                node.create_server(
                    ServiceMapping::Enhanced,
                    &Name::new(&fqn, $name).map_err(|e| ServiceError {
                        service: $name.into(),
                        reason: format!("{e:?}"),
                    })?,
                    &ServiceTypeName::new("rcl_interfaces", $ty),
                    qos::services(),
                    qos::services(),
                )
                .map_err(|e| ServiceError {
                    service: $name.into(),
                    reason: format!("{e:?}"),
                })?
            };
        }
        Ok(ParameterServices {
            list: server!("list_parameters", "ListParameters"),
            get: server!("get_parameters", "GetParameters"),
            types: server!("get_parameter_types", "GetParameterTypes"),
            set: server!("set_parameters", "SetParameters"),
            set_atomically: server!("set_parameters_atomically", "SetParametersAtomically"),
            describe: server!("describe_parameters", "DescribeParameters"),
            params,
            changes,
            events: node.parameter_events_writer(),
            node_name: fqn.clone(),
        })
    }

    /// Answer requests until the future is dropped.
    pub async fn serve(self) {
        let mut list = self.list.receive_request_stream();
        let mut get = self.get.receive_request_stream();
        let mut types = self.types.receive_request_stream();
        let mut set = self.set.receive_request_stream();
        let mut set_atomically = self.set_atomically.receive_request_stream();
        let mut describe = self.describe.receive_request_stream();
        loop {
            futures::select! {
                r = list.select_next_some() => if let Ok((id, req)) = r {
                    let result = self.with_params(|p| list_names(p, &req));
                    respond(&self.list, id, ListParametersResponse { result }).await;
                },
                r = get.select_next_some() => if let Ok((id, req)) = r {
                    let values = self.with_params(|p| req.names.iter().map(|n| p.value(n).map(to_raw).unwrap_or_else(not_set)).collect());
                    respond(&self.get, id, GetParametersResponse { values }).await;
                },
                r = types.select_next_some() => if let Ok((id, req)) = r {
                    let values = self.with_params(|p| req.names.iter().map(|n| p.value(n).map(|v| type_code(v.param_type())).unwrap_or(0)).collect());
                    respond(&self.types, id, GetParameterTypesResponse { values }).await;
                },
                r = set.select_next_some() => if let Ok((id, req)) = r {
                    let results = req.parameter.iter().map(|p| self.set_one(p)).map(result_msg).collect();
                    respond(&self.set, id, SetParametersResponse { results }).await;
                },
                r = set_atomically.select_next_some() => if let Ok((id, req)) = r {
                    let result = result_msg(self.set_all(&req.parameter));
                    respond(&self.set_atomically, id, SetParametersAtomicallyResponse { result }).await;
                },
                r = describe.select_next_some() => if let Ok((id, req)) = r {
                    let values = self.with_params(|p| req.names.iter().map(|n| describe_one(p, n)).collect());
                    respond(&self.describe, id, DescribeParametersResponse { values }).await;
                },
                complete => break,
            }
        }
    }

    fn with_params<R>(&self, f: impl FnOnce(&ParameterSet) -> R) -> R {
        f(&self.params.lock().unwrap())
    }

    fn set_one(&self, p: &raw::Parameter) -> Result<(), ParamError> {
        let value = from_raw(&p.name, &p.value)?;
        self.params.lock().unwrap().set(&p.name, value.clone())?;
        tracing::info!("parameter {} set to {}", p.name, value);
        let change = ParameterChange {
            name: p.name.clone(),
            value,
        };
        self.announce(std::slice::from_ref(&change));
        let _ = self.changes.try_send(change);
        Ok(())
    }

    /// The /parameter_events message of accepted changes.
    fn announce(&self, changes: &[ParameterChange]) {
        let event = parameter_event(&self.node_name, std::time::SystemTime::now(), changes);
        if let Err(e) = self.events.publish(event) {
            tracing::warn!("/parameter_events: {e:?}");
        }
    }

    fn set_all(&self, ps: &[raw::Parameter]) -> Result<(), ParamError> {
        let mut guard = self.params.lock().unwrap();
        let mut trial = guard.clone();
        let mut changes = Vec::new();
        for p in ps {
            let value = from_raw(&p.name, &p.value)?;
            trial.set(&p.name, value.clone())?;
            changes.push(ParameterChange {
                name: p.name.clone(),
                value,
            });
        }
        *guard = trial;
        drop(guard);
        self.announce(&changes);
        for c in changes {
            tracing::info!("parameter {} set to {}", c.name, c.value);
            let _ = self.changes.try_send(c);
        }
        Ok(())
    }
}

/// A ParameterEvent of changed (never new or deleted: declarations are fixed) parameters.
pub(crate) fn parameter_event(
    node: &str,
    at: std::time::SystemTime,
    changes: &[ParameterChange],
) -> raw::ParameterEvent {
    let since = at.duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    raw::ParameterEvent {
        stamp: ros2_client::builtin_interfaces::Time::from_nanos(since.as_nanos() as i64),
        node: node.to_string(),
        new_parameters: vec![],
        changed_parameters: changes
            .iter()
            .map(|c| raw::Parameter {
                name: c.name.clone(),
                value: to_raw(&c.value),
            })
            .collect(),
        deleted_parameters: vec![],
    }
}

fn result_msg(r: Result<(), ParamError>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(e) => {
            tracing::warn!("refused parameter change: {e}");
            raw::SetParametersResult {
                successful: false,
                reason: e.to_string(),
            }
        }
    }
}

fn list_names(p: &ParameterSet, req: &ListParametersRequest) -> ListParametersResult {
    // rclcpp's rule: with no prefixes, names with fewer than `depth` dots (0 = any).
    let within = |rest: &str| req.depth == 0 || (rest.matches('.').count() as u64) < req.depth;
    let mut result = ListParametersResult {
        names: vec![],
        prefixes: vec![],
    };
    for name in p.names() {
        let listed = if req.prefixes.is_empty() {
            within(name)
        } else {
            req.prefixes.iter().any(|pre| {
                name == pre
                    || name
                        .strip_prefix(pre.as_str())
                        .and_then(|r| r.strip_prefix('.'))
                        .is_some_and(within)
            })
        };
        if listed {
            result.names.push(name.to_string());
            if let Some((ns, _)) = name.rsplit_once('.') {
                if !result.prefixes.iter().any(|p| p == ns) {
                    result.prefixes.push(ns.to_string());
                }
            }
        }
    }
    result
}

fn describe_one(p: &ParameterSet, name: &str) -> raw::ParameterDescriptor {
    let mut d = raw::ParameterDescriptor {
        name: name.to_string(),
        r#type: 0,
        description: String::new(),
        additional_constraints: String::new(),
        read_only: false,
        dynamic_typing: false,
        floating_point_range: vec![],
        integer_range: vec![],
    };
    if let Some(spec) = p.spec(name) {
        d.r#type = type_code(spec.param_type());
        d.description = spec.description.clone();
        d.read_only = spec.read_only;
        if spec.read_only {
            d.additional_constraints = "read-only: set at start-up with a params file or -p".into();
        }
        match (spec.range, spec.param_type()) {
            (Some((lo, hi)), ParamType::Integer) => {
                d.integer_range = vec![raw::IntegerRange {
                    from_value: lo as i64,
                    to_value: hi as i64,
                    step: 0,
                }]
            }
            (Some((lo, hi)), _) => {
                d.floating_point_range = vec![raw::FloatingPointRange {
                    from_value: lo,
                    to_value: hi,
                    step: 0.0,
                }]
            }
            _ => {}
        }
    }
    d
}

pub(crate) fn type_code(t: ParamType) -> u8 {
    match t {
        ParamType::Bool => raw::ParameterType::BOOL,
        ParamType::Integer => raw::ParameterType::INTEGER,
        ParamType::Double => raw::ParameterType::DOUBLE,
        ParamType::String => raw::ParameterType::STRING,
        ParamType::BoolArray => raw::ParameterType::BOOL_ARRAY,
        ParamType::IntegerArray => raw::ParameterType::INTEGER_ARRAY,
        ParamType::DoubleArray => raw::ParameterType::DOUBLE_ARRAY,
        ParamType::StringArray => raw::ParameterType::STRING_ARRAY,
    }
}

fn not_set() -> raw::ParameterValue {
    empty_raw(raw::ParameterType::NOT_SET)
}

fn empty_raw(ptype: u8) -> raw::ParameterValue {
    raw::ParameterValue {
        ptype,
        boolean_value: false,
        int_value: 0,
        double_value: 0.0,
        string_value: String::new(),
        byte_array: vec![],
        bool_array: vec![],
        int_array: vec![],
        double_array: vec![],
        string_array: vec![],
    }
}

pub(crate) fn to_raw(v: &ParamValue) -> raw::ParameterValue {
    let mut r = empty_raw(type_code(v.param_type()));
    match v {
        ParamValue::Bool(x) => r.boolean_value = *x,
        ParamValue::Integer(x) => r.int_value = *x,
        ParamValue::Double(x) => r.double_value = *x,
        ParamValue::String(x) => r.string_value = x.clone(),
        ParamValue::BoolArray(x) => r.bool_array = x.clone(),
        ParamValue::IntegerArray(x) => r.int_array = x.clone(),
        ParamValue::DoubleArray(x) => r.double_array = x.clone(),
        ParamValue::StringArray(x) => r.string_array = x.clone(),
    }
    r
}

pub(crate) fn from_raw(name: &str, r: &raw::ParameterValue) -> Result<ParamValue, ParamError> {
    use raw::ParameterType as T;
    Ok(match r.ptype {
        T::BOOL => ParamValue::Bool(r.boolean_value),
        T::INTEGER => ParamValue::Integer(r.int_value),
        T::DOUBLE => ParamValue::Double(r.double_value),
        T::STRING => ParamValue::String(r.string_value.clone()),
        T::BOOL_ARRAY => ParamValue::BoolArray(r.bool_array.clone()),
        T::INTEGER_ARRAY => ParamValue::IntegerArray(r.int_array.clone()),
        T::DOUBLE_ARRAY => ParamValue::DoubleArray(r.double_array.clone()),
        T::STRING_ARRAY => ParamValue::StringArray(r.string_array.clone()),
        other => {
            return Err(ParamError::BadValue {
                origin: "set_parameters".into(),
                key: name.to_string(),
                reason: format!(
                    "parameter type {other} cannot be set here (undeclaring is not allowed)"
                ),
            })
        }
    })
}
