//! [`EpcNode`]: one ROS 2 node of the project, built the same way for every node: command-line
//! arguments, names and remaps, parameters and their services, the clock, logging, and
//! shutdown. A node's `main` builds one, creates its topics through it (names resolved and
//! remapped here, never by the node), and runs its loops with the node's clock.

use std::future::Future;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Context as _;
use epc_msgs::{RosAction, RosMessage, RosService};
use futures::StreamExt;
use ros2_client::action::AsyncActionServer;
use ros2_client::dds::rustdds::DomainParticipant;
use ros2_client::{Client, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, ServiceMapping, Subscription};
use tokio::sync::watch;

use crate::action::ActionServer;
use crate::args::{LogLevel, RosArgs};
use crate::clock::{time_to_ns, RosClock};
use crate::log::Logger;
use crate::names::NodeIdentity;
use crate::params::{NodeParams, ParamStore};
use crate::qos;
use crate::reply::{ReplyGate, TopicReaders};
use crate::service::ServiceServer;

/// The action client of action type `A`.
pub type ActionClient<A> =
    ros2_client::action::ActionClient<<A as RosAction>::Goal, <A as RosAction>::Result, <A as RosAction>::Feedback>;

/// Set when SIGINT or SIGTERM arrives (or [`Shutdown::request`] is called).
#[derive(Clone)]
pub struct Shutdown {
    tx: Arc<watch::Sender<bool>>,
}

impl Shutdown {
    pub fn new() -> Self {
        Self { tx: Arc::new(watch::channel(false).0) }
    }

    /// Also request shutdown on SIGINT and SIGTERM. Needs a tokio runtime.
    pub fn on_signals(self) -> anyhow::Result<Self> {
        use tokio::signal::unix::{signal, SignalKind};
        let mut int = signal(SignalKind::interrupt()).context("installing the SIGINT handler")?;
        let mut term = signal(SignalKind::terminate()).context("installing the SIGTERM handler")?;
        let me = self.clone();
        tokio::spawn(async move {
            tokio::select! { _ = int.recv() => {}, _ = term.recv() => {} }
            me.request();
        });
        Ok(self)
    }

    pub fn request(&self) {
        self.tx.send_replace(true);
    }

    pub fn is_requested(&self) -> bool {
        *self.tx.borrow()
    }

    /// Resolves once shutdown is requested.
    pub async fn wait(&self) {
        let mut rx = self.tx.subscribe();
        let _ = rx.wait_for(|v| *v).await;
    }
}

impl Default for Shutdown {
    fn default() -> Self {
        Self::new()
    }
}

/// Read `ROS_DOMAIN_ID` as rcl does: unset or empty means 0; otherwise 0..=232.
pub fn domain_id_from_env() -> anyhow::Result<u16> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(s) if s.trim().is_empty() => Ok(0),
        Ok(s) => {
            let id: u16 = s.trim().parse().with_context(|| format!("ROS_DOMAIN_ID={s:?} is not a number"))?;
            anyhow::ensure!(id <= 232, "ROS_DOMAIN_ID={id} is outside 0..=232");
            Ok(id)
        }
    }
}

/// A node of the project. `P` is its parameter struct.
pub struct EpcNode<P: NodeParams> {
    node: Node,
    /// The node's DDS participant (what it has discovered gates service and action replies).
    participant: DomainParticipant,
    identity: NodeIdentity,
    args: RosArgs,
    rest_args: Vec<String>,
    params: Arc<ParamStore<P>>,
    clock: RosClock,
    logger: Logger,
    shutdown: Shutdown,
}

impl<P: NodeParams> EpcNode<P> {
    /// Build the node from this process's command line. Needs a tokio runtime.
    pub fn from_env(default_name: &str) -> anyhow::Result<Self> {
        let argv: Vec<String> = std::env::args().skip(1).collect();
        Self::new(default_name, &argv)
    }

    /// Build the node from `argv` (without the program name). Needs a tokio runtime.
    pub fn new(default_name: &str, argv: &[String]) -> anyhow::Result<Self> {
        let (args, rest_args) = RosArgs::parse(argv)?;
        let name = args.resolved_node_name(default_name);
        let namespace = args.resolved_namespace(default_name, "/");
        let identity = NodeIdentity::new(&namespace, &name)?;
        let fqn = identity.fully_qualified_name();
        let params = Arc::new(
            ParamStore::<P>::load(&fqn, &name, &args.params_files, &args.params)
                .with_context(|| format!("node {fqn}"))?,
        );
        let domain_id = domain_id_from_env()?;
        let context =
            ros2_client::Context::with_options(ros2_client::context::ContextOptions::new().domain_id(domain_id))
                .context("creating the DDS participant")?;
        let participant = context.domain_participant();
        let mut node = context
            .new_node(
                NodeName::new(&namespace, &name).map_err(|e| anyhow::anyhow!("node name {fqn}: {e:?}"))?,
                NodeOptions::new().enable_rosout(true).start_parameter_services(false),
            )
            .with_context(|| format!("creating node {fqn}"))?;
        let clock = RosClock::new(params.watch_use_sim_time());
        let logger = Logger::new(
            &fqn,
            args.resolved_log_level(&name).unwrap_or(LogLevel::Info),
            clock.clone(),
            Some(node.logging_handle()),
        );

        // The node's time source: /clock, used whenever use_sim_time is true.
        let clock_topic = node.create_topic(
            &Name::new("/", "clock").map_err(|e| anyhow::anyhow!("{e:?}"))?,
            <epc_msgs::rosgraph_msgs::msg::Clock as RosMessage>::message_type_name(),
            &qos::clock_subscription(),
        )?;
        let clock_sub: Subscription<epc_msgs::rosgraph_msgs::msg::Clock> =
            node.create_subscription(&clock_topic, Some(qos::clock_subscription()))?;
        {
            let clock = clock.clone();
            let logger = logger.clone();
            tokio::spawn(async move {
                let mut stream = Box::pin(clock_sub.async_stream());
                while let Some(sample) = stream.next().await {
                    match sample {
                        Ok((msg, _)) => clock.set_sim_time(time_to_ns(&msg.clock)),
                        Err(e) => logger.warn_throttled("clock_rx", &format!("/clock: cannot read sample: {e:?}")),
                    }
                }
            });
        }
        crate::param_server::start(&mut node, &participant, &fqn, Arc::clone(&params), logger.clone(), clock.clone())?;
        let spinner = node.spinner().context("starting the node spinner")?;
        {
            let logger = logger.clone();
            tokio::spawn(async move {
                if let Err(e) = spinner.spin().await {
                    logger.error(&format!("node spinner stopped: {e:?}"));
                }
            });
        }
        let shutdown = Shutdown::new().on_signals()?;
        if params.snapshot_use_sim_time() {
            logger.info("use_sim_time: following /clock");
        }
        Ok(Self { node, participant, identity, args, rest_args, params, clock, logger, shutdown })
    }

    pub fn identity(&self) -> &NodeIdentity {
        &self.identity
    }

    pub fn fully_qualified_name(&self) -> String {
        self.identity.fully_qualified_name()
    }

    /// Command-line arguments that were not ROS arguments.
    pub fn rest_args(&self) -> &[String] {
        &self.rest_args
    }

    pub fn clock(&self) -> RosClock {
        self.clock.clone()
    }

    pub fn logger(&self) -> Logger {
        self.logger.clone()
    }

    pub fn shutdown(&self) -> Shutdown {
        self.shutdown.clone()
    }

    /// The current parameters (an immutable snapshot).
    pub fn params(&self) -> Arc<P> {
        self.params.snapshot()
    }

    /// Receives each new parameter snapshot after a successful set.
    pub fn params_watch(&self) -> watch::Receiver<Arc<P>> {
        self.params.watch()
    }

    pub fn param_store(&self) -> Arc<ParamStore<P>> {
        Arc::clone(&self.params)
    }

    /// The underlying ros2-client node, for what this layer does not wrap.
    pub fn ros_node(&mut self) -> &mut Node {
        &mut self.node
    }

    /// Expand and remap a topic, service or action name; always absolute.
    pub fn resolve(&self, name: &str) -> anyhow::Result<Name> {
        let full = self.identity.resolve(name, &self.args.remaps)?;
        Name::parse(&full).map_err(|e| anyhow::anyhow!("name {full}: {e:?}"))
    }

    /// The remote readers this node's participant has discovered on `topic` (resolved and
    /// remapped as for [`Self::publisher`]).
    pub fn topic_readers(&self, topic: &str) -> anyhow::Result<TopicReaders> {
        let name = self.resolve(topic)?;
        Ok(TopicReaders::new(self.participant.clone(), format!("rt{}", dds_base_name(&name))))
    }

    pub fn publisher<M: RosMessage>(&mut self, topic: &str, qos: QosProfile) -> anyhow::Result<Publisher<M>> {
        let name = self.resolve(topic)?;
        let t = self.node.create_topic(&name, M::message_type_name(), &qos)?;
        self.node.create_publisher(&t, Some(qos)).with_context(|| format!("publisher {name}"))
    }

    pub fn subscription<M: RosMessage>(&mut self, topic: &str, qos: QosProfile) -> anyhow::Result<Subscription<M>> {
        let name = self.resolve(topic)?;
        let t = self.node.create_topic(&name, M::message_type_name(), &qos)?;
        self.node.create_subscription(&t, Some(qos)).with_context(|| format!("subscription {name}"))
    }

    pub fn service_server<S: RosService>(&mut self, service: &str) -> anyhow::Result<ServiceServer<S>> {
        let name = self.resolve(service)?;
        let server = self
            .node
            .create_server(ServiceMapping::Enhanced, &name, &S::service_type_name(), qos::services(), qos::services())
            .with_context(|| format!("service server {name}"))?;
        let replies = ReplyGate::service(self.participant.clone(), &dds_base_name(&name));
        Ok(ServiceServer { server, replies })
    }

    pub fn service_client<S: RosService>(&mut self, service: &str) -> anyhow::Result<Client<S::Request, S::Response>> {
        let name = self.resolve(service)?;
        self.node
            .create_client(ServiceMapping::Enhanced, &name, &S::service_type_name(), qos::services(), qos::services())
            .with_context(|| format!("service client {name}"))
    }

    pub fn action_server<A: RosAction>(&mut self, action: &str) -> anyhow::Result<ActionServer<A>> {
        let name = self.resolve(action)?;
        let server = self
            .node
            .create_action_server(ServiceMapping::Enhanced, &name, &A::action_type_name(), qos::action_server())
            .with_context(|| format!("action server {name}"))?;
        let replies = ReplyGate::action(self.participant.clone(), &dds_base_name(&name));
        Ok(ActionServer { server: AsyncActionServer::new(server), replies })
    }

    pub fn action_client<A: RosAction>(&mut self, action: &str) -> anyhow::Result<ActionClient<A>> {
        let name = self.resolve(action)?;
        self.node
            .create_action_client(ServiceMapping::Enhanced, &name, &A::action_type_name(), qos::action_client())
            .with_context(|| format!("action client {name}"))
    }
}

/// The DDS name of the resolved (absolute) ROS name `name` without its kind prefix and suffix:
/// `/ns/open_mechanism` (DDS topics are `rq/ns/open_mechanism...Request` and so on).
fn dds_base_name(name: &Name) -> String {
    name.to_string()
}

/// Run a node's async main on a tokio runtime sized for this project's 2-core machines, print
/// the error chain on failure, and turn it into the exit code.
pub fn run<F, Fut>(main: F) -> ExitCode
where
    F: FnOnce() -> Fut,
    Fut: Future<Output = anyhow::Result<()>>,
{
    // The DDS layer (RustDDS, ros2-client) logs through the `log` crate: printed to stderr when
    // RUST_LOG is set (`RUST_LOG=rustdds=debug`), silent otherwise, as before.
    if std::env::var_os("RUST_LOG").is_some() {
        let _ = env_logger::Builder::from_env("RUST_LOG")
            .format(|out, record| {
                use std::io::Write as _;
                let wall = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
                // The node's own line format, wall time: `[LEVEL] [s.us] [module]: text`.
                writeln!(
                    out,
                    "[{}] [{:.6}] [{}]: {}",
                    record.level(),
                    wall.as_secs_f64(),
                    record.target(),
                    record.args()
                )
            })
            .try_init();
    }
    let runtime = match tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: cannot start the tokio runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match runtime.block_on(main()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
