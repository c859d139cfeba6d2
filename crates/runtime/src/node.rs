//! A ROS 2 node as every arm_planner binary starts it: `--ros-args` parsed, parameters
//! declared and overridden, the DDS context from the environment, names resolved with
//! remaps, parameter services and /rosout running, and SIGINT/SIGTERM handled.

use std::path::Path;
use std::sync::{Arc, Mutex};

use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};
use roslibrust::RosMessageType;
use serde::{de::DeserializeOwned, Serialize};

use crate::context::{ContextError, DiscoveryConfig, SecurityConfig};
use crate::logging;
use crate::names::NameResolver;
use crate::parameter_services::{ParameterChange, ParameterServices, ServiceError};
use crate::parameters::{
    self, FromParam, NodeParameters, ParamError, ParamSpec, ParamValue, ParameterSet, SetCheck,
    USE_SIM_TIME,
};
use crate::ros_args::{normalise_namespace, RosArgs, RosArgsError};
use crate::shutdown::Shutdown;

#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Args(#[from] RosArgsError),
    #[error(transparent)]
    Params(#[from] ParamError),
    #[error(transparent)]
    Context(#[from] ContextError),
    #[error(transparent)]
    Service(#[from] ServiceError),
    #[error("cannot create node {name}: {reason}")]
    Create { name: String, reason: String },
    #[error("cannot create {kind} on {topic}: {reason}")]
    Endpoint {
        kind: &'static str,
        topic: String,
        reason: String,
    },
    #[error("cannot install signal handlers: {0}")]
    Signals(#[from] std::io::Error),
}

/// Everything resolved before touching DDS: testable without a network.
#[derive(Debug, Clone)]
pub struct NodeConfig {
    pub name: String,
    pub namespace: String,
    pub args: RosArgs,
    pub params: ParameterSet,
}

impl NodeConfig {
    pub fn new(
        default_name: &str,
        specs: Vec<ParamSpec>,
        args: RosArgs,
    ) -> Result<Self, NodeError> {
        let (name, namespace) = Self::name_of(default_name, &args)?;
        exit_with_usage_if_asked(&name, "", &args, &specs);
        let mut params = ParameterSet::declare(specs)?;
        apply_overrides(&mut params, &fully_qualified(&namespace, &name), &args)?;
        Ok(NodeConfig {
            name,
            namespace,
            args,
            params,
        })
    }

    /// The node's parameters declared from its parameter struct `T` with `defaults` as the
    /// defaults, then overridden; every later change must still read as a `T`.
    pub fn typed<T: NodeParameters>(
        default_name: &str,
        defaults: &T,
        args: RosArgs,
    ) -> Result<Self, NodeError> {
        Self::typed_checked(default_name, defaults, args, |_: &T| Ok(()))
    }

    /// As [`NodeConfig::typed`], and every set of values (at start-up and each live
    /// change) must also pass the node's own `check` (a file that must parse, a change
    /// refused while the arm moves); a refused live change is undone and its reason is
    /// what `ros2 param set` prints.
    pub fn typed_checked<T: NodeParameters>(
        default_name: &str,
        defaults: &T,
        args: RosArgs,
        check: impl Fn(&T) -> Result<(), String> + Send + Sync + 'static,
    ) -> Result<Self, NodeError> {
        let specs = parameters::declarations(defaults)?;
        let (name, namespace) = Self::name_of(default_name, &args)?;
        exit_with_usage_if_asked(&name, &parameters::description::<T>(), &args, &specs);
        let check: SetCheck = Arc::new(move |set: &ParameterSet| {
            let typed = parameters::read::<T>(set)?;
            check(&typed).map_err(|reason| ParamError::Invalid {
                origin: "parameters".into(),
                reason,
            })
        });
        let mut params = ParameterSet::declare(specs)?.checked_by(check);
        apply_overrides(&mut params, &fully_qualified(&namespace, &name), &args)?;
        Ok(NodeConfig {
            name,
            namespace,
            args,
            params,
        })
    }

    /// The value the files and `-p` give `key` for this node, before anything is declared
    /// (for a parameter that decides the defaults of others).
    pub fn peek(
        default_name: &str,
        args: &RosArgs,
        key: &str,
    ) -> Result<Option<ParamValue>, NodeError> {
        let (name, namespace) = Self::name_of(default_name, args)?;
        let fqn = fully_qualified(&namespace, &name);
        let mut found = None;
        for file in &args.params_files {
            let text = std::fs::read_to_string(file).map_err(|e| ParamError::File {
                file: file.clone(),
                reason: e.to_string(),
            })?;
            let origin = file.display().to_string();
            if let Some(v) = parameters::file::peek_yaml(&fqn, &text, &origin, key)? {
                found = Some(v);
            }
        }
        for (node, k, value) in &args.params {
            if k == key && selects(node.as_deref(), &fqn) {
                found = Some(value.clone());
            }
        }
        Ok(found)
    }

    fn name_of(default_name: &str, args: &RosArgs) -> Result<(String, String), NodeError> {
        let name = args
            .node_name
            .clone()
            .unwrap_or_else(|| default_name.to_string());
        let namespace = match &args.namespace {
            Some(ns) => ns.clone(),
            None => normalise_namespace("/")?,
        };
        Ok((name, namespace))
    }

    /// The parameters as the struct `T` they were declared from.
    pub fn parameters<T: NodeParameters>(&self) -> Result<T, ParamError> {
        parameters::read(&self.params)
    }

    pub fn fully_qualified_name(&self) -> String {
        fully_qualified(&self.namespace, &self.name)
    }

    pub fn resolver(&self) -> NameResolver {
        NameResolver::new(&self.namespace, &self.name, &self.args.remaps)
    }
}

fn fully_qualified(ns: &str, name: &str) -> String {
    format!("{}/{}", ns.trim_end_matches('/'), name)
}

/// `--help`: the usage on stdout and exit 0, before anything touches DDS or a file (as a
/// command-line parser's `--help` does).
fn exit_with_usage_if_asked(name: &str, about: &str, args: &RosArgs, specs: &[ParamSpec]) {
    if args.wants_help() {
        print!("{}", crate::help::usage(name, about, specs));
        std::process::exit(0);
    }
}

/// Whether `-p node:name:=value` (or a plain `-p`) is meant for the node `fqn`.
fn selects(node: Option<&str>, fqn: &str) -> bool {
    let base = fqn.rsplit('/').next().unwrap_or(fqn);
    node.is_none_or(|n| n == base || n == fqn)
}

/// The files and `-p` overrides of `args` for the node `node_fqn` (`/ns/name`), in ROS 2's
/// order: files first, in the order given, then `-p`.
fn apply_overrides(
    params: &mut ParameterSet,
    node_fqn: &str,
    args: &RosArgs,
) -> Result<(), ParamError> {
    for file in &args.params_files {
        params.apply_file(node_fqn, Path::new(file))?;
    }
    for (node, key, value) in &args.params {
        if selects(node.as_deref(), node_fqn) {
            params.override_value("--ros-args -p", node_fqn, key, value.clone())?;
        }
    }
    Ok(())
}

pub struct RosNode {
    /// Always `Some` but in `drop`, which ends it before the spinner ([`RosNode::ros`]).
    node: Option<Node>,
    /// Held so that the DDS participant is dropped here, after the background tasks, on
    /// the thread that drops the node (its drop sends the dispose and joins discovery).
    _participant: Context,
    config: NodeConfig,
    resolver: NameResolver,
    params: Arc<Mutex<ParameterSet>>,
    changes: smol::channel::Receiver<ParameterChange>,
    services: Option<ParameterServices>,
    /// The spinner and the parameter services ([`RosNode::spawn_background`]): they hold
    /// the DDS participant, so they end before the node does.
    background: Vec<smol::Task<()>>,
    shutdown: Shutdown,
}

impl Drop for RosNode {
    fn drop(&mut self) {
        // Its DDS threads end now, on purpose.
        crate::dds_health::mark_stopping();
        // The ros2-client node goes first: its drop tells the spinner to stop (the spinner
        // must still be there to hear it, or ros2-client logs an error). Ending the
        // background tasks then drops their handles on the participant, which is dropped
        // with this node and disposes of itself: peers forget this node at once instead
        // of keeping its endpoints (and their samples) until its lease expires.
        drop(self.node.take());
        let tasks = std::mem::take(&mut self.background);
        smol::block_on(async {
            for task in tasks {
                task.cancel().await;
            }
        });
    }
}

impl RosNode {
    /// Parse this process's command line and start the node. Logging is set up first,
    /// so every later error is reported the usual way.
    pub fn from_env_args(default_name: &str, specs: Vec<ParamSpec>) -> Result<Self, NodeError> {
        let args = Self::args_from_env()?;
        let config = NodeConfig::new(default_name, specs, args)?;
        Self::start(config)
    }

    /// This process's command line, with logging set up from its `--ros-args`.
    pub fn args_from_env() -> Result<RosArgs, NodeError> {
        let args = RosArgs::parse(std::env::args())?;
        logging::init(args.log_level, args.stdout_logs.unwrap_or(true));
        Ok(args)
    }

    /// Starts the node with its parameters declared from the struct `T` (defaults from
    /// `defaults`) and returns them read back with every override applied.
    pub fn with_parameters<T: NodeParameters>(
        default_name: &str,
        args: RosArgs,
        defaults: &T,
    ) -> Result<(Self, T), NodeError> {
        Self::with_checked_parameters(default_name, args, defaults, |_: &T| Ok(()))
    }

    /// As [`RosNode::with_parameters`], with the node's own check of every set of values
    /// ([`NodeConfig::typed_checked`]).
    pub fn with_checked_parameters<T: NodeParameters>(
        default_name: &str,
        args: RosArgs,
        defaults: &T,
        check: impl Fn(&T) -> Result<(), String> + Send + Sync + 'static,
    ) -> Result<(Self, T), NodeError> {
        let config = NodeConfig::typed_checked(default_name, defaults, args, check)?;
        let params = config.parameters()?;
        Ok((Self::start(config)?, params))
    }

    pub fn start(config: NodeConfig) -> Result<Self, NodeError> {
        let shutdown = Shutdown::install()?;
        let security = SecurityConfig::from_env()?;
        let context = DiscoveryConfig::from_env()?.create_context(security.as_ref())?;
        let use_sim_time = config.params.get::<bool>(USE_SIM_TIME)?;
        let rosout = config.args.rosout_logs.unwrap_or(true);
        let node_name =
            NodeName::new(&config.namespace, &config.name).map_err(|e| NodeError::Create {
                name: config.fully_qualified_name(),
                reason: format!("{e:?}"),
            })?;
        let options = NodeOptions::new()
            .enable_rosout(rosout)
            // Our own services serve the parameters (with descriptions); ros2-client's
            // store only keeps use_sim_time so that its clock follows /clock.
            .start_parameter_services(false)
            .declare_parameter(
                USE_SIM_TIME,
                ros2_client::ParameterValue::Boolean(use_sim_time),
            );
        let mut node = context
            .new_node(node_name, options)
            .map_err(|e| NodeError::Create {
                name: config.fully_qualified_name(),
                reason: format!("{e:?}"),
            })?;
        if rosout {
            let logger = config
                .fully_qualified_name()
                .trim_start_matches('/')
                .replace('/', ".");
            logging::attach_rosout(node.logging_handle(), logger);
        }
        let params = Arc::new(Mutex::new(config.params.clone()));
        let (tx, changes) = smol::channel::bounded(64);
        let services = ParameterServices::new(&mut node, params.clone(), tx)?;
        let resolver = config.resolver();
        tracing::info!(
            "node {} started on ROS_DOMAIN_ID {}",
            config.fully_qualified_name(),
            context.domain_id()
        );
        crate::dds_health::watch(config.fully_qualified_name());
        Ok(RosNode {
            node: Some(node),
            _participant: context,
            config,
            resolver,
            params,
            changes,
            services: Some(services),
            background: Vec::new(),
            shutdown,
        })
    }

    /// The ros2-client node under this one.
    pub fn ros(&self) -> &Node {
        self.node
            .as_ref()
            .expect("the node lives until RosNode is dropped")
    }

    pub(crate) fn ros_mut(&mut self) -> &mut Node {
        self.node
            .as_mut()
            .expect("the node lives until RosNode is dropped")
    }

    /// Run the node's background work (discovery, graph info, parameter services) on
    /// smol's global executor. Call once, before waiting for messages.
    pub fn spawn_background(&mut self) -> Result<(), NodeError> {
        let spinner = self.ros_mut().spinner().map_err(|e| NodeError::Create {
            name: self.config.fully_qualified_name(),
            reason: format!("spinner: {e:?}"),
        })?;
        let name = self.config.fully_qualified_name();
        self.background.push(smol::spawn(async move {
            if let Err(e) = spinner.spin().await {
                tracing::error!("{name}: the node's spinner stopped: {e:?}");
            }
        }));
        if let Some(services) = self.services.take() {
            self.background.push(smol::spawn(services.serve()));
        }
        Ok(())
    }

    pub fn config(&self) -> &NodeConfig {
        &self.config
    }

    pub fn fully_qualified_name(&self) -> String {
        self.config.fully_qualified_name()
    }

    /// A parameter's current value (including live changes).
    pub fn param<T: FromParam>(&self, name: &str) -> Result<T, ParamError> {
        self.params.lock().unwrap().get(name)
    }

    /// The current parameters (including live changes) as the struct `T` the node
    /// declared them from ([`NodeConfig::typed`]).
    pub fn parameters<T: NodeParameters>(&self) -> Result<T, ParamError> {
        parameters::read(&self.params.lock().unwrap())
    }

    /// Changes accepted through the parameter services, in order.
    pub fn parameter_changes(&self) -> smol::channel::Receiver<ParameterChange> {
        self.changes.clone()
    }

    pub fn shutdown(&self) -> Shutdown {
        self.shutdown.clone()
    }

    /// The fully qualified name `topic` resolves to (namespace, `~`, remaps).
    pub fn resolve(&self, topic: &str) -> Result<String, NodeError> {
        Ok(self.resolver.resolve(topic)?)
    }

    /// A service's or an action's name, resolved like a topic, and how to report a failure
    /// to create its `kind` ("service client", ...).
    pub(crate) fn endpoint_name(
        &self,
        kind: &'static str,
        name: &str,
    ) -> Result<(Name, impl Fn(String) -> NodeError), NodeError> {
        let full = self.resolve(name)?;
        let parsed = Name::parse(&full);
        let err = move |reason: String| NodeError::Endpoint {
            kind,
            topic: full.clone(),
            reason,
        };
        let parsed = parsed.map_err(|e| err(format!("{e:?}")))?;
        Ok((parsed, err))
    }

    fn topic<T: RosMessageType>(
        &mut self,
        name: &str,
        qos: &QosProfile,
    ) -> Result<(ros2_client::dds::rustdds::Topic, String), NodeError> {
        let full = self.resolve(name)?;
        let (pkg, ty) = crate::service::split_type(T::DESCRIPTION.ros_type_name);
        let endpoint_err = |reason: String| NodeError::Endpoint {
            kind: "topic",
            topic: full.clone(),
            reason,
        };
        let topic_name = Name::parse(&full).map_err(|e| endpoint_err(format!("{e:?}")))?;
        let topic = self
            .ros_mut()
            .create_topic(&topic_name, MessageTypeName::new(pkg, ty), qos)
            .map_err(|e| endpoint_err(format!("{e:?}")))?;
        Ok((topic, full))
    }

    pub fn publisher<T: RosMessageType + Serialize>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Publisher<T>, NodeError> {
        let (topic, full) = self.topic::<T>(name, &qos)?;
        self.ros_mut()
            .create_publisher(&topic, Some(qos))
            .map_err(|e| NodeError::Endpoint {
                kind: "publisher",
                topic: full,
                reason: format!("{e:?}"),
            })
    }

    pub fn subscription<T: RosMessageType + DeserializeOwned + 'static>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Subscription<T>, NodeError> {
        let (topic, full) = self.topic::<T>(name, &qos)?;
        self.ros_mut()
            .create_subscription(&topic, Some(qos))
            .map_err(|e| NodeError::Endpoint {
                kind: "subscription",
                topic: full,
                reason: format!("{e:?}"),
            })
    }

    /// Subscriptions matched to `publisher` (readers discovered on its topic).
    pub fn matched_subscriptions<T: Serialize>(&self, publisher: &Publisher<T>) -> usize {
        publisher.get_subscription_count(self.ros())
    }

    /// Subscriptions discovered on a topic (resolved like any topic name), from any node.
    pub fn topic_subscriptions(&self, topic: &str) -> Result<usize, NodeError> {
        Ok(self.ros().subscription_count(&self.resolve(topic)?))
    }

    /// Now, as a message stamp (follows /clock when use_sim_time is set).
    pub fn now(&self) -> arm_planner_msgs::builtin_interfaces::Time {
        arm_planner_msgs::convert::stamp_from_nanos(self.ros().time_now().to_nanos())
    }
}

/// A std_msgs/Header stamped now.
pub fn header(node: &RosNode, frame_id: &str) -> arm_planner_msgs::std_msgs::Header {
    arm_planner_msgs::std_msgs::Header {
        stamp: node.now(),
        frame_id: frame_id.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parameters::ParamValue;

    fn args(a: &[&str]) -> RosArgs {
        RosArgs::parse(std::iter::once("x").chain(a.iter().copied())).unwrap()
    }

    #[test]
    fn config_applies_name_namespace_and_params() {
        let dir = std::env::temp_dir().join(format!("arm_planner_cfg_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("p.yaml");
        std::fs::write(
            &file,
            "/robots/probe:\n  ros__parameters:\n    rate: 50.0\n    label: from_file\n",
        )
        .unwrap();
        let cfg = NodeConfig::new(
            "demo",
            vec![
                ParamSpec::new("rate", 10.0, "Hz"),
                ParamSpec::new("label", "x", "text"),
            ],
            args(&[
                "--ros-args",
                "-r",
                "__node:=probe",
                "-r",
                "__ns:=/robots",
                "--params-file",
                file.to_str().unwrap(),
                "-p",
                "label:=from_cli",
            ]),
        )
        .unwrap();
        assert_eq!(cfg.fully_qualified_name(), "/robots/probe");
        assert_eq!(cfg.params.get::<f64>("rate").unwrap(), 50.0);
        assert_eq!(
            cfg.params.value("label"),
            Some(&ParamValue::String("from_cli".into()))
        );
        assert_eq!(
            cfg.resolver().resolve("joint_states").unwrap(),
            "/robots/joint_states"
        );
        std::fs::remove_dir_all(dir).ok();
    }

    #[derive(serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
    struct Probe {
        /// Must name a file that exists.
        #[schemars(extend("readOnly" = false))]
        file: String,
        rate: f64,
    }

    #[test]
    fn the_nodes_own_check_refuses_an_override_and_a_live_change_and_keeps_the_old_value() {
        let exists = |p: &Probe| {
            Path::new(&p.file)
                .exists()
                .then_some(())
                .ok_or_else(|| format!("file: {} does not exist", p.file))
        };
        let defaults = Probe {
            file: "/".into(),
            rate: 1.0,
        };
        let err = NodeConfig::typed_checked(
            "demo",
            &defaults,
            args(&["--ros-args", "-p", "file:=/nope"]),
            exists,
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("file: /nope does not exist"),
            "{err}"
        );

        let mut cfg = NodeConfig::typed_checked("demo", &defaults, args(&[]), exists).unwrap();
        let err = cfg
            .params
            .set("file", ParamValue::String("/nope".into()))
            .unwrap_err();
        assert!(err.to_string().contains("does not exist"), "{err}");
        assert_eq!(
            cfg.parameters::<Probe>().unwrap().file,
            "/",
            "the change was undone"
        );
        cfg.params
            .set("file", ParamValue::String("/tmp".into()))
            .unwrap();
        assert_eq!(cfg.parameters::<Probe>().unwrap().file, "/tmp");
    }

    #[test]
    fn missing_params_file_names_the_file() {
        let err = NodeConfig::new(
            "demo",
            vec![],
            args(&["--ros-args", "--params-file", "/nonexistent/p.yaml"]),
        )
        .unwrap_err();
        assert!(err.to_string().contains("/nonexistent/p.yaml"), "{err}");
    }
}
