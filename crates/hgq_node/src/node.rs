//! [`HgqNode`]: a ros2-client node set up the ROS way (environment, command
//! line, parameters, remapping, logging, sim time, shutdown).

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use futures::StreamExt;
use hgq_msgs::rosgraph_msgs::Clock as ClockMsg;
use hgq_msgs::RosType;
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, QosProfile,
    ROSTime, Subscription,
};
use rustdds::{DomainParticipantBuilder, QosPolicies, QosPolicyBuilder};
use serde::de::DeserializeOwned;
use serde::Serialize;
use tokio::sync::watch;
use tokio::task::JoinHandle;

use crate::args::{parse_args, ArgsError, RosArgs};
pub use crate::clock::Clock;
use crate::env::{DiscoveryRange, EnvError, RosEnv};
use crate::limits::{Bounded, FixedLimits, Limits};
use crate::logging::{install_log_bridge, logger_name, uninstall_log_bridge, Logger};
use crate::names::{resolve, validate_namespace, validate_node_name, NameError};
use crate::params::{check_range, coerce, ParamError, Range};
use crate::shutdown::Shutdown;

/// Anything that can stop a node from starting or an operation on it.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// Bad environment variable.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// Bad command line.
    #[error(transparent)]
    Args(#[from] ArgsError),
    /// Bad parameter value, name or params file.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Bad node, namespace or topic name.
    #[error(transparent)]
    Name(#[from] NameError),
    /// A parameter that was never declared.
    #[error("parameter {0:?} is not declared")]
    UnknownParam(String),
    /// A parameter read with the wrong type.
    #[error("parameter {name:?} is {actual}, not {wanted}")]
    ParamType {
        /// Parameter name.
        name: String,
        /// Requested type.
        wanted: &'static str,
        /// What it holds.
        actual: String,
    },
    /// A bad message type name.
    #[error("bad message type name {0:?} (use pkg/msg/Type)")]
    TypeName(String),
    /// No tokio runtime to run the node's tasks.
    #[error("HgqNode must be built inside a tokio runtime")]
    NoRuntime,
    /// DDS / ros2-client failure.
    #[error("DDS: {0}")]
    Dds(String),
    /// Secure mode that cannot start.
    #[error(transparent)]
    Security(#[from] crate::security::SecurityError),
    /// Signal handler installation failed.
    #[error("signal handlers: {0}")]
    Signal(#[from] std::io::Error),
}

fn dds<E: std::fmt::Display>(e: E) -> NodeError {
    NodeError::Dds(e.to_string())
}

/// The participant builder with the enclave's DDS Security plugins.
#[cfg(feature = "secure")]
fn secure_participant(
    dpb: DomainParticipantBuilder,
    dir: &std::path::Path,
) -> Result<DomainParticipantBuilder, NodeError> {
    Ok(crate::security::configure(dpb, dir))
}

/// Without the `secure` feature there is no DDS Security: refused, never
/// unsecured (not reached: `build` refuses first).
#[cfg(not(feature = "secure"))]
fn secure_participant(
    _dpb: DomainParticipantBuilder,
    _dir: &std::path::Path,
) -> Result<DomainParticipantBuilder, NodeError> {
    Err(crate::security::SecurityError::NotBuilt.into())
}

/// Values convertible into a parameter value (for [`HgqNodeBuilder::declare`]).
pub trait IntoParameterValue {
    /// Convert.
    fn into_parameter_value(self) -> ParameterValue;
}

macro_rules! into_pv {
    ($t:ty, $v:ident => $e:expr) => {
        impl IntoParameterValue for $t {
            fn into_parameter_value(self) -> ParameterValue {
                let $v = self;
                $e
            }
        }
    };
}
into_pv!(ParameterValue, v => v);
into_pv!(f64, v => ParameterValue::Double(v));
into_pv!(i64, v => ParameterValue::Integer(v));
into_pv!(i32, v => ParameterValue::Integer(v.into()));
into_pv!(u32, v => ParameterValue::Integer(v.into()));
into_pv!(bool, v => ParameterValue::Boolean(v));
into_pv!(&str, v => ParameterValue::String(v.to_string()));
into_pv!(String, v => ParameterValue::String(v));
into_pv!(Vec<f64>, v => ParameterValue::DoubleArray(v));
into_pv!(Vec<i64>, v => ParameterValue::IntegerArray(v));
into_pv!(Vec<bool>, v => ParameterValue::BooleanArray(v));
into_pv!(Vec<String>, v => ParameterValue::StringArray(v));

/// A declared parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    /// Name.
    pub name: String,
    /// Default value (fixes the type).
    pub default: ParameterValue,
    /// What it does, with unit and the reason for the default.
    pub description: String,
    /// The range a numeric value must lie in, if declared with one.
    pub range: Option<Range>,
}

fn type_name(v: &ParameterValue) -> String {
    format!("{:?}", v.to_parameter_type())
}

/// A snapshot of a node's current parameter values. Get one from
/// [`HgqNode::params`] (a watch channel: `changed().await` fires on every set,
/// local or through `ros2 param set`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Params {
    values: BTreeMap<String, ParameterValue>,
    /// Incremented on every change.
    pub version: u64,
}

macro_rules! getter {
    ($fn:ident, $t:ty, $variant:ident, $wanted:expr) => {
        /// Typed read; errors when missing or of another type.
        pub fn $fn(&self, name: &str) -> Result<$t, NodeError> {
            match self.get(name)? {
                ParameterValue::$variant(v) => Ok(v.clone()),
                other => Err(NodeError::ParamType {
                    name: name.to_string(),
                    wanted: $wanted,
                    actual: type_name(other),
                }),
            }
        }
    };
}

impl Params {
    /// The raw value.
    pub fn get(&self, name: &str) -> Result<&ParameterValue, NodeError> {
        self.values
            .get(name)
            .ok_or_else(|| NodeError::UnknownParam(name.to_string()))
    }
    getter!(f64, f64, Double, "double");
    getter!(i64, i64, Integer, "integer");
    getter!(bool, bool, Boolean, "bool");
    getter!(string, String, String, "string");
    getter!(f64_array, Vec<f64>, DoubleArray, "double array");
    getter!(i64_array, Vec<i64>, IntegerArray, "integer array");
    getter!(bool_array, Vec<bool>, BooleanArray, "bool array");
    getter!(string_array, Vec<String>, StringArray, "string array");

    /// All names and values.
    pub fn iter(&self) -> impl Iterator<Item = (&String, &ParameterValue)> {
        self.values.iter()
    }
}

/// Builder for [`HgqNode`]; see [`HgqNode::builder`].
#[must_use]
pub struct HgqNodeBuilder {
    name: String,
    namespace: String,
    args: Option<Vec<String>>,
    env: Option<RosEnv>,
    params: Vec<ParamSpec>,
    signals: bool,
}

impl HgqNodeBuilder {
    /// Default namespace (before `-r __ns:=`); `/` if not given.
    pub fn namespace(mut self, ns: &str) -> Self {
        self.namespace = ns.to_string();
        self
    }

    /// Command line to parse instead of `std::env::args()` (include argv\[0\]).
    pub fn args<I, S>(mut self, args: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.args = Some(args.into_iter().map(Into::into).collect());
        self
    }

    /// Environment to use instead of the process environment.
    pub fn env(mut self, env: RosEnv) -> Self {
        self.env = Some(env);
        self
    }

    /// Declare a parameter with its default and description. Overrides from
    /// the command line / params files replace the default (an integer is
    /// accepted for a double); the type may not change afterwards.
    pub fn declare(
        mut self,
        name: &str,
        default: impl IntoParameterValue,
        description: &str,
    ) -> Self {
        self.params.push(ParamSpec {
            name: name.to_string(),
            default: default.into_parameter_value(),
            description: description.to_string(),
            range: None,
        });
        self
    }

    /// Declare a numeric parameter whose value must lie in `[min, max]`
    /// ([`crate::params::check_range`]): a start value out of range stops
    /// [`HgqNodeBuilder::build`] with an error naming the parameter, and a set
    /// (`ros2 param set`, [`HgqNode::set_param`]) out of range is refused with
    /// the reason, the old value kept. Every numeric parameter of the suite's
    /// nodes has one.
    pub fn declare_range(
        mut self,
        name: &str,
        default: impl IntoParameterValue,
        min: f64,
        max: f64,
        description: &str,
    ) -> Self {
        self.params.push(ParamSpec {
            name: name.to_string(),
            default: default.into_parameter_value(),
            description: description.to_string(),
            range: Some(Range { min, max }),
        });
        self
    }

    /// Do not install SIGINT/SIGTERM handlers (tests, embedding).
    pub fn without_signal_handlers(mut self) -> Self {
        self.signals = false;
        self
    }

    /// Create the DDS participant, node, parameter services and helpers.
    /// Must be called inside a tokio runtime.
    pub fn build(self) -> Result<HgqNode, NodeError> {
        let rt = tokio::runtime::Handle::try_current().map_err(|_| NodeError::NoRuntime)?;
        // A hostile sample's buffers must not stay in the heap once freed.
        crate::memory::release_large_buffers();
        let env = match self.env {
            Some(e) => e,
            None => RosEnv::from_env()?,
        };
        let argv = self.args.unwrap_or_else(|| std::env::args().collect());
        let (ros, user_args) = parse_args(argv)?;

        validate_node_name(&self.name)?;
        let name = ros.node_name(&self.name);
        let namespace = ros.namespace(&self.name, &self.namespace);
        validate_node_name(&name)?;
        validate_namespace(&namespace)?;
        let fqn = if namespace == "/" {
            format!("/{name}")
        } else {
            format!("{namespace}/{name}")
        };

        let lname = logger_name(&namespace, &name);
        let logger = Logger::new(&lname, ros.level_for(&lname));
        if ros.stdout_logs == Some(false) {
            logger.set_stdout(false);
        }
        let ext_level = if ros.external_lib_logs == Some(false) {
            ros2_client::ros2::LogLevel::Fatal
        } else {
            ros.logger_levels
                .iter()
                .rev()
                .find(|(l, _)| l == "rustdds" || l == "ros2_client")
                .map(|(_, l)| *l)
                .unwrap_or(ros2_client::ros2::LogLevel::Warn)
        };
        install_log_bridge(&logger, ext_level);
        for w in &env.warnings {
            logger.warn(w);
        }

        // Effective values: defaults, then overrides in command line order.
        let mut values: BTreeMap<String, ParameterValue> = BTreeMap::new();
        let mut descriptions = BTreeMap::new();
        for p in &self.params {
            crate::params::validate_param_name(&p.name)?;
            values.insert(p.name.clone(), p.default.clone());
            descriptions.insert(p.name.clone(), p.description.clone());
        }
        let mut use_sim_time = false;
        let mut ignored = Vec::new();
        for (pname, v) in ros.param_overrides(&fqn)? {
            if pname == "use_sim_time" {
                match v {
                    ParameterValue::Boolean(b) => use_sim_time = b,
                    other => {
                        return Err(ParamError::BadValue {
                            name: pname,
                            reason: format!("must be a bool, got {}", type_name(&other)),
                        }
                        .into())
                    }
                }
            } else if let Some(default) = self.params.iter().find(|p| p.name == pname) {
                let v = coerce(&pname, &default.default, v)?;
                values.insert(pname, v);
            } else if !ignored.contains(&pname) {
                ignored.push(pname);
            }
        }
        for p in &ignored {
            logger.warn(format!(
                "parameter {p:?} was given but {fqn} does not declare it; ignored"
            ));
        }
        let ranges: BTreeMap<String, Range> = self
            .params
            .iter()
            .filter_map(|p| p.range.map(|r| (p.name.clone(), r)))
            .collect();
        for (name, range) in &ranges {
            if let Some(v) = values.get(name) {
                check_range(name, v, range)?;
            }
        }

        // DDS participant with the discovery range of the environment.
        let mut dpb = DomainParticipantBuilder::new(env.domain_id);
        if let Some(nets) = env.discovery_range.only_networks() {
            dpb = dpb.with_only_networks(nets);
        }
        if env.discovery_range == DiscoveryRange::Off {
            dpb = dpb.same_host_loopback(false);
        }
        if let Some(sec) = &env.security {
            if !crate::security::AVAILABLE {
                return Err(crate::security::SecurityError::NotBuilt.into());
            }
            let enclave = sec.enclave(ros.enclave.as_deref(), &fqn);
            let dir = sec.enclave_dir(&enclave)?;
            dpb = secure_participant(dpb, &dir)?;
            logger.info(format!(
                "secure mode: DDS Security with enclave {enclave} ({})",
                dir.display()
            ));
        }
        let participant = dpb.build().map_err(|e| match &env.security {
            Some(sec) => NodeError::Dds(format!(
                "secure mode: the participant was refused with keystore {}: {e}",
                sec.keystore.display()
            )),
            None => dds(e),
        })?;
        let context = Context::from_domain_participant(participant).map_err(dds)?;

        let mut snapshot = Params {
            values: values.clone(),
            version: 0,
        };
        snapshot
            .values
            .insert("use_sim_time".into(), ParameterValue::Boolean(use_sim_time));
        let (params_tx, params_rx) = watch::channel(snapshot);
        let params_tx = Arc::new(params_tx);

        let mut opts = NodeOptions::new().enable_rosout(ros.rosout_logs.unwrap_or(true));
        for (k, v) in &values {
            opts = opts.declare_parameter(k, v.clone());
        }
        if use_sim_time {
            opts = opts.declare_parameter("use_sim_time", ParameterValue::Boolean(true));
        }
        // Sets out of range are refused before they apply (the reason goes back
        // in SetParametersResult).
        opts = opts.parameter_validator(Box::new(move |n: &str, v: &ParameterValue| match ranges
            .get(n)
        {
            Some(r) => check_range(n, v, r).map_err(|e| e.to_string()),
            None => Ok(()),
        }));
        let tx = Arc::clone(&params_tx);
        opts = opts.parameter_set_action(Box::new(move |n: &str, v: &ParameterValue| {
            tx.send_modify(|p| {
                match v {
                    ParameterValue::NotSet => p.values.remove(n),
                    v => p.values.insert(n.to_string(), v.clone()),
                };
                p.version += 1;
            });
            Ok(())
        }));

        let node_name = NodeName::new(&namespace, &name).map_err(dds)?;
        // RustDDS readers and writers hold only a weak reference to their
        // participant: one dropped after the participant's event loop has
        // stopped logs "Cannot remove Reader/Writer ... Disconnected". So every
        // endpoint made here holds this (see [`Keep`]), and the participant goes
        // only after the last of them.
        let keep = Keep::new(context.clone());
        let mut node = context.new_node(node_name, opts).map_err(dds)?;
        drop(context);
        let spinner = node.spinner().map_err(dds)?;
        let spinner_task = rt.spawn(async move {
            if let Err(e) = spinner.spin().await {
                log::error!("spinner stopped: {e}");
            }
        });

        let clock = Clock::system();
        clock.set_sim(use_sim_time);
        let clock_topic = node
            .create_topic(
                &Name::new("/", "clock").map_err(dds)?,
                MessageTypeName::new("rosgraph_msgs", "Clock"),
                &crate::qos::clock(),
            )
            .map_err(dds)?;
        let clock_sub = BoundedSubscription::<ClockMsg> {
            sub: node
                .create_subscription(&clock_topic, Some(crate::qos::clock()))
                .map_err(dds)?,
            seed: Bounded::new(crate::limits::CLOCK),
            _keep: keep.clone(),
        };

        logger.attach_rosout(node.logging_handle());
        let node = Arc::new(Mutex::new(node));
        let mut tasks = Vec::new();
        let c = clock.clone();
        tasks.push(rt.spawn(async move {
            let mut s = std::pin::pin!(clock_sub.async_stream());
            while let Some(m) = s.next().await {
                if let Ok((m, _)) = m {
                    c.set_sim_now(ROSTime::from_nanos(m.clock.as_nanos()));
                }
            }
        }));
        // use_sim_time is handled inside ros2-client without a callback: poll it.
        let (n2, c2, tx2) = (Arc::clone(&node), clock.clone(), Arc::clone(&params_tx));
        tasks.push(rt.spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_millis(100));
            loop {
                tick.tick().await;
                let v = n2.lock().ok().and_then(|n| n.get_parameter("use_sim_time"));
                if let Some(ParameterValue::Boolean(b)) = v {
                    if b != c2.is_sim() {
                        c2.set_sim(b);
                        tx2.send_modify(|p| {
                            p.values
                                .insert("use_sim_time".into(), ParameterValue::Boolean(b));
                            p.version += 1;
                        });
                    }
                }
            }
        }));

        let shutdown = if self.signals {
            Shutdown::install()?
        } else {
            Shutdown::new()
        };

        logger.debug(format!(
            "node {fqn} up: domain {}, discovery {:?}",
            env.domain_id, env.discovery_range
        ));
        // The initial values are not a change.
        let mut params_rx = params_rx;
        params_rx.mark_unchanged();
        Ok(HgqNode {
            node: Some(node),
            keep: Some(keep),
            name,
            namespace,
            fqn,
            ros_args: ros,
            user_args,
            env,
            logger,
            params_rx,
            descriptions,
            clock,
            shutdown,
            tasks,
            spinner_task: Some(spinner_task),
        })
    }
}

/// A running node. Create it with [`HgqNode::builder`] inside a tokio runtime.
///
/// Dropping it stops its tasks and the DDS node; [`HgqNode::close`] does the
/// same and waits (bounded) until the participant has said goodbye.
pub struct HgqNode {
    node: Option<Arc<Mutex<Node>>>,
    keep: Option<Keep>,
    name: String,
    namespace: String,
    fqn: String,
    ros_args: RosArgs,
    user_args: Vec<String>,
    env: RosEnv,
    logger: Logger,
    params_rx: watch::Receiver<Params>,
    descriptions: BTreeMap<String, String>,
    clock: Clock,
    shutdown: Shutdown,
    tasks: Vec<JoinHandle<()>>,
    spinner_task: Option<JoinHandle<()>>,
}

/// What keeps a node's DDS participant alive: a share of its ros2-client
/// [`Context`].
///
/// A RustDDS reader or writer refers to its participant weakly and, when
/// dropped, asks the participant's event loop to remove it; once the last
/// `Context` is gone that loop has stopped, and the drop logs
/// `Cannot remove Reader ... TrySendError::Disconnected` (rustdds
/// `dds/pubsub.rs`, `remove_reader` / `remove_writer`). Every endpoint
/// [`HgqNode`] hands out holds a `Keep` *after* its DDS entity (struct fields
/// drop in order), so whatever the order they are dropped in, the participant
/// outlives them. [`HgqNode::close`] warns if any is still open when it runs:
/// the participant then leaves only when the last one is dropped.
#[derive(Clone)]
pub(crate) struct Keep(Arc<Context>);

impl Keep {
    fn new(context: Context) -> Keep {
        Keep(Arc::new(context))
    }

    fn context(&self) -> &Context {
        &self.0
    }

    /// How many endpoints (and tasks) besides the node share it.
    fn others(&self) -> usize {
        Arc::strong_count(&self.0) - 1
    }
}

/// A subscription whose samples are decoded within [`Limits`]
/// ([`crate::limits::Bounded`]): a sample over them is an `Err` of the stream
/// (`ReadError::Deserialization`, its reason starting with
/// [`crate::limits::REFUSED`]) and is never decoded. It keeps the node's DDS
/// participant alive until it is dropped (see [`HgqNode::close`]).
pub struct BoundedSubscription<T> {
    sub: Subscription<T>,
    seed: Bounded<T>,
    // After `sub`: the reader is removed while the participant still runs.
    _keep: Keep,
}

/// A publisher ([`ros2_client::Publisher`], which it dereferences to) that
/// keeps the node's DDS participant alive until it is dropped, so its writer is
/// always removed cleanly (see [`HgqNode::close`]).
pub struct Publisher<T: Serialize> {
    inner: ros2_client::Publisher<T>,
    // After `inner`: the writer is removed while the participant still runs.
    _keep: Keep,
}

impl<T: Serialize> std::ops::Deref for Publisher<T> {
    type Target = ros2_client::Publisher<T>;

    fn deref(&self) -> &Self::Target {
        &self.inner
    }
}

/// A ros2-client endpoint (service server, action server...) made with
/// [`HgqNode::with_ros2_node`], holding the node's DDS participant alive like
/// [`Publisher`] and [`BoundedSubscription`] do; it dereferences to the
/// endpoint. Make one with [`HgqNode::kept`].
pub struct Kept<E> {
    inner: E,
    // After `inner`: its readers and writers go while the participant runs.
    _keep: Keep,
}

impl<E> std::ops::Deref for Kept<E> {
    type Target = E;

    fn deref(&self) -> &E {
        &self.inner
    }
}

impl<T: DeserializeOwned + 'static> BoundedSubscription<T> {
    /// Samples (and errors) as they come.
    pub fn async_stream(
        &self,
    ) -> impl futures::stream::FusedStream<
        Item = ros2_client::ReadResult<(T, ros2_client::MessageInfo)>,
    > + '_ {
        self.sub.async_stream_seed(self.seed.clone())
    }

    /// The next sample, if any.
    pub fn take(&self) -> ros2_client::ReadResult<Option<(T, ros2_client::MessageInfo)>> {
        self.sub.take_seed(self.seed.clone())
    }

    /// The limits samples are decoded within.
    pub fn limits(&self) -> Limits {
        self.seed.limits()
    }

    /// The ros2-client subscription (its GUID, matched publishers).
    pub fn inner(&self) -> &Subscription<T> {
        &self.sub
    }
}

/// Parse `pkg/msg/Type` or `pkg/Type`.
pub fn parse_type_name(t: &str) -> Result<MessageTypeName, NodeError> {
    let parts: Vec<&str> = t.split('/').collect();
    let ok = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    match parts.as_slice() {
        [p, "msg", ty] | [p, ty] if ok(p) && ok(ty) => Ok(MessageTypeName::new(p, ty)),
        _ => Err(NodeError::TypeName(t.to_string())),
    }
}

impl HgqNode {
    /// Start building node `name` (its name in code; `-r __node:=` may change it).
    pub fn builder(name: &str) -> HgqNodeBuilder {
        HgqNodeBuilder {
            name: name.to_string(),
            namespace: "/".to_string(),
            args: None,
            env: None,
            params: Vec::new(),
            signals: true,
        }
    }

    /// Node base name (after remapping).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Namespace (after remapping).
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// Fully qualified node name.
    pub fn fully_qualified_name(&self) -> &str {
        &self.fqn
    }

    /// The parsed `--ros-args`.
    pub fn ros_args(&self) -> &RosArgs {
        &self.ros_args
    }

    /// The command line without ROS arguments (argv\[0\] first).
    pub fn user_args(&self) -> &[String] {
        &self.user_args
    }

    /// The ROS environment in use.
    pub fn ros_env(&self) -> &RosEnv {
        &self.env
    }

    /// The node's logger (stdout + /rosout).
    pub fn logger(&self) -> &Logger {
        &self.logger
    }

    /// The shutdown flag (SIGINT/SIGTERM).
    pub fn shutdown(&self) -> &Shutdown {
        &self.shutdown
    }

    /// The node's clock (honours `use_sim_time`).
    pub fn clock(&self) -> &Clock {
        &self.clock
    }

    /// Current time (sim time if `use_sim_time`).
    pub fn now(&self) -> ROSTime {
        self.clock.now()
    }

    /// A watch on the current parameter values.
    pub fn params(&self) -> watch::Receiver<Params> {
        self.params_rx.clone()
    }

    /// Current value of a parameter.
    pub fn param(&self, name: &str) -> Result<ParameterValue, NodeError> {
        self.params_rx.borrow().get(name).cloned()
    }

    /// Current value of a double parameter.
    pub fn param_f64(&self, name: &str) -> Result<f64, NodeError> {
        self.params_rx.borrow().f64(name)
    }

    /// Current value of an integer parameter.
    pub fn param_i64(&self, name: &str) -> Result<i64, NodeError> {
        self.params_rx.borrow().i64(name)
    }

    /// Current value of a bool parameter.
    pub fn param_bool(&self, name: &str) -> Result<bool, NodeError> {
        self.params_rx.borrow().bool(name)
    }

    /// Current value of a string parameter.
    pub fn param_str(&self, name: &str) -> Result<String, NodeError> {
        self.params_rx.borrow().string(name)
    }

    /// Description given at declaration.
    pub fn param_description(&self, name: &str) -> Option<&str> {
        self.descriptions.get(name).map(String::as_str)
    }

    /// Set a declared parameter from node code (same rules as a remote set).
    pub fn set_param(&self, name: &str, value: impl IntoParameterValue) -> Result<(), NodeError> {
        let v = value.into_parameter_value();
        self.with_node(|n| n.set_parameter(name, v))?
            .map_err(|reason| ParamError::BadValue {
                name: name.to_string(),
                reason,
            })?;
        Ok(())
    }

    fn with_node<R>(&self, f: impl FnOnce(&mut Node) -> R) -> Result<R, NodeError> {
        let node = self
            .node
            .as_ref()
            .ok_or_else(|| NodeError::Dds("node closed".into()))?;
        let mut g = node
            .lock()
            .map_err(|_| NodeError::Dds("node lock poisoned".into()))?;
        Ok(f(&mut g))
    }

    /// The fully qualified name `topic` resolves to (expansion + remapping).
    pub fn resolve_topic(&self, topic: &str) -> Result<String, NodeError> {
        Ok(resolve(
            topic,
            &self.ros_args.remaps,
            &self.namespace,
            &self.name,
        )?)
    }

    fn topic(
        &self,
        topic: &str,
        type_name: &str,
        qos: &QosProfile,
    ) -> Result<rustdds::Topic, NodeError> {
        let fqn = self.resolve_topic(topic)?;
        let tn = parse_type_name(type_name)?;
        let name = Name::parse(&fqn).map_err(dds)?;
        self.with_node(|n| n.create_topic(&name, tn, qos))?
            .map_err(dds)
    }

    /// A publisher of the hgq_msgs type `T` on `topic` (remapped) with `qos`.
    pub fn publisher<T: Serialize + RosType>(
        &self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Publisher<T>, NodeError> {
        self.publisher_with_type(topic, &T::ros_name(), qos)
    }

    /// A subscription to `topic` (remapped) of the fixed-size hgq_msgs type `T`
    /// (PoseStamped, Odometry, Twist, ...), decoded within `T`'s
    /// [`FixedLimits`]. Read it with `async_stream()` / `take()`.
    pub fn subscription<T: DeserializeOwned + RosType + FixedLimits + 'static>(
        &self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<BoundedSubscription<T>, NodeError> {
        self.subscription_with_type(topic, &T::ros_name(), qos, T::LIMITS)
    }

    /// A subscription to `topic` (remapped) of the hgq_msgs type `T`, whose
    /// samples are decoded within `limits` (a larger one is an error of the
    /// stream and is never allocated; see [`crate::limits`]).
    pub fn subscription_limited<T: DeserializeOwned + RosType + 'static>(
        &self,
        topic: &str,
        qos: QosProfile,
        limits: Limits,
    ) -> Result<BoundedSubscription<T>, NodeError> {
        self.subscription_with_type(topic, &T::ros_name(), qos, limits)
    }

    /// A publisher of `T` (serde mirror of ROS type `type_name`, e.g.
    /// `std_msgs/msg/String`) on `topic` (remapped) with `qos`.
    pub fn publisher_with_type<T: Serialize>(
        &self,
        topic: &str,
        type_name: &str,
        qos: QosProfile,
    ) -> Result<Publisher<T>, NodeError> {
        let t = self.topic(topic, type_name, &qos)?;
        let inner = self
            .with_node(|n| n.create_publisher(&t, Some(qos)))?
            .map_err(dds)?;
        Ok(Publisher {
            inner,
            _keep: self.keep()?,
        })
    }

    /// A subscription to `topic` (remapped) carrying `type_name`, with `qos`,
    /// decoded within `limits`. Its DDS topic keeps at most the history depth of
    /// samples in the reader's cache (RustDDS keeps 64 without a resource limit),
    /// so a refused sample is dropped as soon as that many newer ones arrived.
    pub fn subscription_with_type<T: DeserializeOwned + 'static>(
        &self,
        topic: &str,
        type_name: &str,
        qos: QosProfile,
        limits: Limits,
    ) -> Result<BoundedSubscription<T>, NodeError> {
        let fqn = self.resolve_topic(topic)?;
        let tn = parse_type_name(type_name)?;
        let name = Name::parse(&fqn).map_err(dds)?;
        let node_name = NodeName::new(&self.namespace, &self.name).map_err(dds)?;
        self.dds_subscription(
            name.to_dds_name("rt", &node_name, ""),
            tn.dds_msg_type(),
            qos,
            limits,
        )
    }

    /// A subscription to the DDS topic `dds_name` (no ROS name expansion, e.g.
    /// `ros_discovery_info`) of DDS type `dds_type`, with `qos`, decoded within
    /// `limits`; the reader's cache keeps at most the history depth.
    pub fn dds_subscription<T: DeserializeOwned + 'static>(
        &self,
        dds_name: String,
        dds_type: String,
        qos: QosProfile,
        limits: Limits,
    ) -> Result<BoundedSubscription<T>, NodeError> {
        let depth = match qos.history {
            ros2_client::qos::History::KeepLast { depth } => depth.max(1),
            ros2_client::qos::History::KeepAll => 64,
        };
        let depth = i32::try_from(depth).unwrap_or(i32::MAX);
        let keep = QosPolicyBuilder::new()
            .resource_limits(rustdds::policy::ResourceLimits {
                max_samples: depth,
                max_instances: 1,
                max_samples_per_instance: depth,
            })
            .build();
        let dds_qos = QosPolicies::from(&qos).modify_by(&keep);
        let t = self
            .domain_participant()?
            .create_topic(dds_name, dds_type, &dds_qos, rustdds::TopicKind::NoKey)
            .map_err(dds)?;
        let sub = self
            .with_node(|n| n.create_subscription(&t, Some(qos)))?
            .map_err(dds)?;
        Ok(BoundedSubscription {
            sub,
            seed: Bounded::new(limits),
            _keep: self.keep()?,
        })
    }

    /// The DDS topic `topic` (remapped) carrying `type_name`, for readers and
    /// writers made on [`HgqNode::domain_participant`] directly (e.g. a reader
    /// with its own `DeserializerAdapter` that keeps the serialized bytes).
    pub fn dds_topic(
        &self,
        topic: &str,
        type_name: &str,
        qos: &QosProfile,
    ) -> Result<rustdds::Topic, NodeError> {
        self.topic(topic, type_name, qos)
    }

    fn keep(&self) -> Result<Keep, NodeError> {
        self.keep
            .clone()
            .ok_or_else(|| NodeError::Dds("node closed".into()))
    }

    /// The node's DDS participant. Readers and writers made on it directly do
    /// not keep it alive: drop them before [`HgqNode::close`].
    pub fn domain_participant(&self) -> Result<rustdds::DomainParticipant, NodeError> {
        Ok(self.keep()?.context().domain_participant())
    }

    /// Run `f` with the underlying ros2-client node (services, actions...).
    /// Names passed to ros2-client directly are NOT remapped. What `f` makes
    /// does not keep the participant alive: wrap it with [`HgqNode::kept`] or
    /// drop it before [`HgqNode::close`].
    pub fn with_ros2_node<R>(&self, f: impl FnOnce(&mut Node) -> R) -> Result<R, NodeError> {
        self.with_node(f)
    }

    /// `endpoint` (made with [`HgqNode::with_ros2_node`]) holding the node's
    /// DDS participant alive until it is dropped.
    pub fn kept<E>(&self, endpoint: E) -> Result<Kept<E>, NodeError> {
        Ok(Kept {
            inner: endpoint,
            _keep: self.keep()?,
        })
    }

    /// Stop tasks, drop the DDS node and participant and wait (at most 2 s)
    /// for the spinner to finish, so the leaving is announced before exit.
    ///
    /// The order of a clean stop (no "Cannot remove Reader" from RustDDS):
    /// the caller's endpoints first (drop every publisher, subscription,
    /// service and action server before calling this), then the node's own
    /// tasks (the `/clock` reader), then the ros2-client node, whose spinner
    /// drops its parameter services and `ros_discovery_info` reader as it
    /// ends, and last the participant, whose event loop is thus still running
    /// when each reader and writer is removed. An endpoint still open here
    /// is warned about and keeps the participant until it is dropped.
    pub async fn close(mut self) {
        let tasks: Vec<_> = self.tasks.drain(..).collect();
        for t in &tasks {
            t.abort();
        }
        for t in tasks {
            let _ = tokio::time::timeout(Duration::from_secs(1), t).await;
        }
        let spinner = self.spinner_task.take();
        self.teardown();
        if let Some(h) = spinner {
            let _ = tokio::time::timeout(Duration::from_secs(2), h).await;
        }
        // Now the participant goes, announcing its leaving.
        if let Some(keep) = self.keep.take() {
            let open = keep.others();
            if open > 0 {
                self.logger.warn(format!(
                    "{open} DDS endpoint(s) still open at close: the participant leaves when they are dropped"
                ));
            }
        }
        // Give the DDS threads a moment to send the goodbye.
        tokio::time::sleep(Duration::from_millis(50)).await;
    }

    fn teardown(&mut self) {
        for t in self.tasks.drain(..) {
            t.abort();
        }
        self.logger.detach_rosout();
        uninstall_log_bridge();
        // Dropping the ros2-client Node stops its spinner and removes it from
        // the ROS graph.
        self.node.take();
    }
}

impl Drop for HgqNode {
    fn drop(&mut self) {
        self.teardown();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_names() {
        let t = parse_type_name("std_msgs/msg/String").unwrap();
        assert_eq!(t.package_name(), "std_msgs");
        assert_eq!(t.type_name(), "String");
        assert!(parse_type_name("std_msgs/String").is_ok());
        for bad in ["", "String", "a/b/c/d", "a//b", "a/srv/B/", "a b/c"] {
            assert!(parse_type_name(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn params_getters() {
        let mut p = Params::default();
        p.values.insert("g".into(), ParameterValue::Double(1.5));
        assert_eq!(p.f64("g").unwrap(), 1.5);
        assert!(matches!(p.i64("g"), Err(NodeError::ParamType { .. })));
        assert!(matches!(p.f64("x"), Err(NodeError::UnknownParam(_))));
    }
}
