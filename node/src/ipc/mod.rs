//! The pipeline's use of iceoryx2, in one place: where its files live ([`config`]), one node
//! per process, every data topic a publish-subscribe service plus an event service of the same
//! name that wakes its receivers, opened by every process with the same quality of service;
//! and, in [`cleanup`], the cleanup of what crashed processes leave in shared memory.
//!
//! By default the pipeline uses iceoryx2's own configuration, so a user's runs and `iox2 node
//! list` see each other. Two environment variables give a run a domain of its own, which every
//! process of the run inherits from `acrl run` (the tests give each test one):
//! - `ACRL_IPC_ROOT`: iceoryx2's root folder, where its node and service files live
//!   (iceoryx2's default: `/tmp/iceoryx2/`);
//! - `ACRL_IPC_PREFIX`: the prefix of every iceoryx2 file, those in `/dev/shm` among them
//!   (iceoryx2's default: `iox2_`).

use acrl_shared::services::{Topic, WATCHED, node_name, service_name, watch_service_name};
use iceoryx2::node::NodeCreationFailure;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::{BackpressureAction, BackpressureInfo};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::fmt::Debug;
use std::sync::OnceLock;
use std::time::Duration;

/// The environment variable naming iceoryx2's root folder for a run's processes.
pub const ROOT_VAR: &str = "ACRL_IPC_ROOT";
/// The environment variable naming the prefix of a run's iceoryx2 files.
pub const PREFIX_VAR: &str = "ACRL_IPC_PREFIX";

/// The iceoryx2 service flavour: inter-process, shared memory.
pub type Svc = ipc::Service;

/// The most publishers (and notifiers, and listeners) of one topic. The roles' status alone
/// has one per role and the supervisor's, and the ports of a killed process stay registered
/// until its node is cleaned up, for good where iceoryx2 fails to clean it: room for many
/// generations, so a role restarted again and again can always open its ports.
const MAX_PORTS: usize = 32;
/// The most subscribers of one topic.
const MAX_SUBSCRIBERS: usize = 16;
/// The most nodes on one service.
const MAX_NODES: usize = 32;
/// How often opening a service is tried again after a crashed process got in its way: found
/// but gone before it could be opened (the crashed process's clean-up removed it meanwhile), or
/// hanging in a creation whose remains were then removed.
const RACES_RETRIED: u32 = 3;
/// How many samples a topic keeps for a subscriber that connects late: a restarted recorder
/// gets again what its dead predecessor had not made durable (see `pace::record_window`).
pub const HISTORY: usize = 4096;
/// How much of it a restarted role on the loop asks for: a few ticks more than the resend
/// windows, so that it does not step ticks long gone again.
pub const LOOP_HISTORY: usize = 64;
/// The most samples any subscriber can hold unread.
const MAX_BUFFER: usize = 4096;
/// A subscriber's buffer on the loop (the loop never lets more than a few pile up).
pub const LOOP_BUFFER: usize = 256;
/// The recorder's buffer: it may fall behind the loop for a moment and must lose nothing.
pub const RECORDER_BUFFER: usize = MAX_BUFFER;
/// The most watchers (`acrl watch`) of a run at once: the subscribers of each watched copy.
const MAX_WATCHERS: usize = 8;
/// A watcher's buffer on a watched copy, and the most it can hold. A watcher takes its
/// samples once a frame (20 Hz): in realtime that is a few; in lockstep the oldest of a
/// frame's ticks are overwritten, which a dashboard of the last seconds does not miss.
pub const WATCH_BUFFER: usize = 256;
/// How long a publisher waits for a full subscriber before it gives up on it: long enough
/// for any live subscriber to catch up, short enough that a dead one cannot stall the loop.
const BACKPRESSURE_LIMIT: Duration = Duration::from_millis(500);

/// The settings every process opens a run's services with, for a process not built here (the
/// Python package) that must open them alike: a service opened with other settings is refused.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ServiceSettings {
    /// History of every data topic.
    pub history: usize,
    /// The history a subscriber of a role on the loop asks for (`history_request`).
    pub loop_history: usize,
    /// History of the topics of which only the newest sample matters.
    pub history_latest_only: usize,
    pub subscriber_max_buffer_size: usize,
    pub max_publishers: usize,
    pub max_subscribers: usize,
    pub max_nodes: usize,
    /// Notifiers and listeners of an event service, each.
    pub max_event_ports: usize,
    pub event_id_max_value: usize,
    /// The topics that overwrite their oldest sample (safe overflow) instead of waiting.
    pub lossy: Vec<&'static str>,
    /// The topics of which a late subscriber gets the newest sample only.
    pub latest_only: Vec<&'static str>,
}

/// Whether `topic` may overwrite old samples: the advisory ones. The data topics never do.
fn is_lossy(topic: Topic) -> bool {
    matches!(topic, Topic::Status | Topic::Info | Topic::Sources | Topic::Recorded)
}

/// Whether only the newest sample of `topic` matters to a late subscriber.
fn is_latest_only(topic: Topic) -> bool {
    matches!(topic, Topic::Info | Topic::Sources | Topic::Recorded)
}

/// The settings of a run's services.
pub fn service_settings() -> ServiceSettings {
    let all = [Topic::Status, Topic::Info, Topic::Sources, Topic::Recorded];
    ServiceSettings {
        history: HISTORY,
        loop_history: LOOP_HISTORY,
        history_latest_only: 1,
        subscriber_max_buffer_size: MAX_BUFFER,
        max_publishers: MAX_PORTS,
        max_subscribers: MAX_SUBSCRIBERS,
        max_nodes: MAX_NODES,
        max_event_ports: MAX_PORTS,
        event_id_max_value: 1,
        lossy: all.into_iter().filter(|t| is_lossy(*t)).map(Topic::name).collect(),
        latest_only: all.into_iter().filter(|t| is_latest_only(*t)).map(Topic::name).collect(),
    }
}

/// Quiets iceoryx2's own log (it warns that no config file exists, which is expected);
/// `IOX2_LOG_LEVEL` turns it back on.
pub fn init_logging() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// iceoryx2's configuration with the root folder `root` and the file prefix `prefix` laid over
/// it, where given.
pub fn domain_config(root: Option<&str>, prefix: Option<&str>) -> Result<Config, IpcError> {
    // Reading iceoryx2's configuration warns that there is no config file, as expected.
    init_logging();
    let mut cfg = Config::global_config().clone();
    if let Some(root) = root.filter(|r| !r.is_empty()) {
        // iceoryx2 joins file names to the root as they are: it must end in a separator.
        let dir = if root.ends_with('/') { root.to_string() } else { format!("{root}/") };
        let path = Path::new(dir.as_bytes()).map_err(|e| IpcError::Domain {
            var: ROOT_VAR,
            value: root.into(),
            what: "path",
            reason: format!("{e:?}"),
        })?;
        cfg.global.set_root_path(&path);
    }
    if let Some(prefix) = prefix.filter(|p| !p.is_empty()) {
        cfg.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| IpcError::Domain {
            var: PREFIX_VAR,
            value: prefix.into(),
            what: "file name",
            reason: format!("{e:?}"),
        })?;
    }
    Ok(cfg)
}

/// This process's iceoryx2 configuration: iceoryx2's own, with [`ROOT_VAR`] and [`PREFIX_VAR`]
/// laid over it. Every node and every scan of iceoryx2's files in the pipeline uses it.
pub fn config() -> Result<&'static Config, IpcError> {
    static CONFIG: OnceLock<Result<Config, IpcError>> = OnceLock::new();
    let var = |name| std::env::var(name).ok();
    CONFIG
        .get_or_init(|| domain_config(var(ROOT_VAR).as_deref(), var(PREFIX_VAR).as_deref()))
        .as_ref()
        .map_err(Clone::clone)
}

/// A process's node in a run.
pub struct Ipc {
    node: Node<Svc>,
    run: String,
}

fn svc_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| IpcError::Name {
        what: "service",
        name: name.into(),
        reason: format!("{e:?}"),
    })
}

/// How a publish-subscribe service is set up.
#[derive(Debug, Clone, Copy)]
struct Qos {
    /// Safe overflow: a full subscriber loses its oldest sample instead of holding the
    /// publisher up.
    lossy: bool,
    history: usize,
    max_buffer: usize,
    max_subscribers: usize,
}

/// Turns an open-or-create failure into an error a user can act on.
fn open_error(
    run: &str,
    service: &str,
    type_name: &'static str,
    e: PublishSubscribeOpenOrCreateError,
) -> IpcError {
    match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::IncompatibleTypes,
        ) => IpcError::Layout { service: service.into(), type_name, run: run.into() },
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::IncompatibleOverflowBehavior,
        )
        | PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::DoesNotSupportRequestedMinBufferSize
            | PublishSubscribeOpenError::DoesNotSupportRequestedMinHistorySize,
        ) => IpcError::Settings { service: service.into(), reason: format!("{e:?}") },
        e => IpcError::port("open service", service, e),
    }
}

/// How often a node's creation is tried when iceoryx2 fails it with an internal error.
const NODE_CREATION_TRIES: u32 = 10;
/// The pause between two tries.
const NODE_CREATION_PAUSE: Duration = Duration::from_millis(20);

impl Ipc {
    /// Creates the node `acrl/<run>/<role>`.
    pub fn new(run: &str, role: &str) -> Result<Self, IpcError> {
        let name = node_name(run, role);
        let node_name = NodeName::new(&name).map_err(|e| IpcError::Name {
            what: "node",
            name: name.clone(),
            reason: format!("{e:?}"),
        })?;
        let cfg = config()?;
        let create = || {
            NodeBuilder::new()
                .config(cfg)
                .name(&node_name)
                .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
                .create::<Svc>()
        };
        // A node's files are made in folders of the domain that a process leaving it may be
        // removing at that moment (the last one out cleans up); iceoryx2 then fails with an
        // internal error, and the folders are there again on the next try.
        let mut tries = 1;
        let node = loop {
            match create() {
                Err(NodeCreationFailure::InternalError) if tries < NODE_CREATION_TRIES => {
                    tries += 1;
                    std::thread::sleep(NODE_CREATION_PAUSE);
                }
                r => break r.map_err(|e| IpcError::Node { node: name, reason: format!("{e:?}") })?,
            }
        };
        Ok(Self { node, run: run.to_string() })
    }

    /// The run's name.
    pub fn run(&self) -> &str {
        &self.run
    }

    /// The iceoryx2 node.
    pub fn node(&self) -> &Node<Svc> {
        &self.node
    }

    fn pubsub<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic,
    ) -> Result<PubSubFactory<Svc, T, ()>, IpcError> {
        // Every process opens a topic with the same settings; the lossy ones (status, info,
        // sources) may overwrite old samples, the data topics never do. Of info and sources
        // only the newest sample matters, so that is all a late subscriber gets.
        let qos = Qos {
            lossy: is_lossy(topic),
            history: if is_latest_only(topic) { 1 } else { HISTORY },
            max_buffer: MAX_BUFFER,
            max_subscribers: MAX_SUBSCRIBERS,
        };
        self.pubsub_named(&service_name(&self.run, topic), qos)
    }

    /// The lossy copy of a watched topic (see [`WATCHED`]): it overwrites what a watcher has
    /// not taken, keeps no history (a watcher wants what comes from now on) and has room for
    /// [`MAX_WATCHERS`] subscribers.
    fn watch_pubsub<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic,
    ) -> Result<PubSubFactory<Svc, T, ()>, IpcError> {
        let qos = Qos { lossy: true, history: 0, max_buffer: WATCH_BUFFER, max_subscribers: MAX_WATCHERS };
        self.pubsub_named(&watch_service_name(&self.run, topic), qos)
    }

    fn pubsub_named<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        name: &str,
        qos: Qos,
    ) -> Result<PubSubFactory<Svc, T, ()>, IpcError> {
        self.pubsub_attempt(name, qos, RACES_RETRIED)
    }

    fn pubsub_attempt<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        name: &str,
        qos: Qos,
        retries: u32,
    ) -> Result<PubSubFactory<Svc, T, ()>, IpcError> {
        let type_name = std::any::type_name::<T>();
        let service = svc_name(name)?;
        let opened = self
            .node
            .service_builder(&service)
            .publish_subscribe::<T>()
            .enable_safe_overflow(qos.lossy)
            .history_size(qos.history)
            .subscriber_max_buffer_size(qos.max_buffer)
            .max_publishers(MAX_PORTS)
            .max_subscribers(qos.max_subscribers)
            .max_nodes(MAX_NODES)
            .open_or_create();
        match opened {
            Err(PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                PublishSubscribeOpenError::HangsInCreation,
            )) if retries > 0 => {
                self.clear_half_created_services();
                self.pubsub_attempt(name, qos, retries - 1)
            }
            // Found, then gone before it was opened: the last process that held it died in
            // between and its clean-up removed it. Creating it is then this process's part.
            Err(PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                PublishSubscribeOpenError::DoesNotExist,
            )) if retries > 0 => self.pubsub_attempt(name, qos, retries - 1),
            r => r.map_err(|e| open_error(&self.run, name, type_name, e)),
        }
    }

    fn event(
        &self,
        topic: Topic,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<Svc>, IpcError> {
        self.event_attempt(topic, RACES_RETRIED)
    }

    fn event_attempt(
        &self,
        topic: Topic,
        retries: u32,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<Svc>, IpcError> {
        let opened = self
            .node
            .service_builder(&svc_name(&service_name(&self.run, topic))?)
            .event()
            // Only the default event id is used; a listener scans every id on each wake.
            .event_id_max_value(1)
            .max_notifiers(MAX_PORTS)
            .max_listeners(MAX_PORTS)
            .max_nodes(MAX_NODES)
            .open_or_create();
        match opened {
            Err(EventOpenOrCreateError::EventOpenError(EventOpenError::HangsInCreation)) if retries > 0 => {
                self.clear_half_created_services();
                self.event_attempt(topic, retries - 1)
            }
            // As for a publish-subscribe service: gone between finding and opening it.
            Err(EventOpenOrCreateError::EventOpenError(EventOpenError::DoesNotExist)) if retries > 0 => {
                self.event_attempt(topic, retries - 1)
            }
            r => r.map_err(|e| IpcError::port("open event service", service_name(&self.run, topic), e)),
        }
    }

    /// After iceoryx2 gave up on a service that hangs in its creation: removes what processes
    /// killed while creating a service leave (their dead nodes, which iceoryx2's cleanup takes
    /// the service with, unfinished descriptions, descriptions without their dynamic part), so
    /// that opening it again can succeed. Remains too young to be judged are removed at the
    /// next try, after iceoryx2 has waited for them once more.
    fn clear_half_created_services(&self) {
        let cfg = self.node.config();
        cleanup_dead_nodes_in(cfg);
        remove_half_created_services(cfg);
        remove_services_without_dynamic_part(cfg);
    }

    /// A publisher on `topic` with its notifier.
    pub fn outbox<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic,
    ) -> Result<Outbox<T>, IpcError> {
        let publisher = self
            .pubsub::<T>(topic)?
            .publisher_builder()
            .set_backpressure_handler(|info: &BackpressureInfo| {
                if info.elapsed_time < BACKPRESSURE_LIMIT {
                    BackpressureAction::Retry
                } else {
                    BackpressureAction::DiscardData
                }
            })
            .create()
            .map_err(|e| IpcError::port("publish on", service_name(&self.run, topic), e))?;
        let notifier = self
            .event(topic)?
            .notifier_builder()
            .create()
            .map_err(|e| IpcError::port("notify on", service_name(&self.run, topic), e))?;
        let copy = if WATCHED.contains(&topic) { self.watch_copy(topic) } else { None };
        Ok(Outbox { publisher, notifier, topic, copy })
    }

    /// The publisher of a watched topic's lossy copy. The copy is for a person looking on:
    /// a role whose copy cannot be opened says so in its log and goes on without it.
    fn watch_copy<T: Debug + ZeroCopySend + Copy + 'static>(&self, topic: Topic) -> Option<WatchCopy<T>> {
        let opened = self.watch_pubsub::<T>(topic).and_then(|service| {
            let publisher = service
                .publisher_builder()
                .create()
                .map_err(|e| IpcError::port("publish on", watch_service_name(&self.run, topic), e))?;
            Ok(WatchCopy { publisher, service })
        });
        opened.map_err(|e| tracing::warn!("no copy of {} for acrl watch: {e}", topic.name())).ok()
    }

    /// A subscriber on the lossy copy of the watched `topic` (see [`WATCHED`]), holding up to
    /// [`WATCH_BUFFER`] samples: its publishers overwrite what it has not taken, so it can
    /// never hold them up. Without a listener: a watcher looks once a frame.
    pub fn watch_reader<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic,
    ) -> Result<Reader<T>, IpcError> {
        let name = watch_service_name(&self.run, topic);
        let subscriber =
            self.watch_pubsub::<T>(topic)?.subscriber_builder().buffer_size(WATCH_BUFFER).create().map_err(
                |e| match e {
                    iceoryx2::port::subscriber::SubscriberCreateError::ExceedsMaxSupportedSubscribers => {
                        IpcError::Watchers { run: self.run.clone(), max: MAX_WATCHERS }
                    }
                    e => IpcError::port("subscribe to", name, e),
                },
            )?;
        Ok(Reader { subscriber, topic })
    }

    /// A subscriber on `topic` holding up to `buffer` samples, with its listener.
    pub fn inbox<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic,
        buffer: usize,
    ) -> Result<Inbox<T>, IpcError> {
        self.inbox_woken_by(topic, topic, buffer)
    }

    /// A subscriber on `topic` holding up to `buffer` samples, with a listener on the event
    /// `wake` instead of the topic's own: for a receiver that need not wake on every sample
    /// (see [`super::pace`]).
    pub fn inbox_woken_by<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic,
        wake: Topic,
        buffer: usize,
    ) -> Result<Inbox<T>, IpcError> {
        Ok(Inbox { reader: self.reader(topic, buffer)?, listener: self.event_listener(wake)? })
    }

    /// A subscriber on `topic` holding up to `buffer` samples, without a listener: for a
    /// receiver woken by another topic (the recorder), which then spares every publisher
    /// of this topic a wake-up per sample. It asks for [`LOOP_HISTORY`] samples of history.
    pub fn reader<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic,
        buffer: usize,
    ) -> Result<Reader<T>, IpcError> {
        self.reader_with_history(topic, buffer, LOOP_HISTORY)
    }

    /// The recorder's subscriber on a data topic: [`RECORDER_BUFFER`] samples, and the whole
    /// [`HISTORY`], which holds what a dead recorder had not made durable.
    pub fn recorder_reader<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic,
    ) -> Result<Reader<T>, IpcError> {
        self.reader_with_history(topic, RECORDER_BUFFER, HISTORY)
    }

    fn reader_with_history<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic,
        buffer: usize,
        history: usize,
    ) -> Result<Reader<T>, IpcError> {
        let buffer = buffer.min(MAX_BUFFER);
        let history = if is_latest_only(topic) { 1 } else { history.min(buffer) };
        let subscriber = self
            .pubsub::<T>(topic)?
            .subscriber_builder()
            .buffer_size(buffer)
            .history_request(history)
            .create()
            .map_err(|e| IpcError::port("subscribe to", service_name(&self.run, topic), e))?;
        Ok(Reader { subscriber, topic })
    }

    /// A notifier on an event-only topic (no payload), such as [`Topic::Refresh`].
    pub fn event_notifier(&self, topic: Topic) -> Result<Notifier<Svc>, IpcError> {
        self.event(topic)?
            .notifier_builder()
            .create()
            .map_err(|e| IpcError::port("notify on", service_name(&self.run, topic), e))
    }

    /// A listener on an event-only topic (no payload), such as [`Topic::Refresh`].
    pub fn event_listener(&self, topic: Topic) -> Result<Listener<Svc>, IpcError> {
        self.event(topic)?
            .listener_builder()
            .create()
            .map_err(|e| IpcError::port("listen on", service_name(&self.run, topic), e))
    }

    /// Whether a run named `run` has its info service, i.e. whether it is running.
    pub fn run_exists(&self, run: &str) -> Result<bool, IpcError> {
        let name = svc_name(&service_name(run, Topic::Info))?;
        <Svc as iceoryx2::service::Service>::does_exist(
            &name,
            self.node.config(),
            MessagingPattern::PublishSubscribe,
        )
        .map_err(|e| IpcError::port("look up run", run, e))
    }
}

/// What a lingering process does for the samples it has sent: offers its history to the
/// subscribers that have connected since (see [`Outbox::refresh`]).
pub trait Refresh {
    /// Connects new subscribers (they receive the history) and wakes them.
    fn refresh(&self);
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Refresh for Outbox<T> {
    fn refresh(&self) {
        Outbox::refresh(self);
    }
}

/// Sends samples on one topic and wakes its receivers.
pub struct Outbox<T: Debug + ZeroCopySend + Copy + 'static> {
    publisher: Publisher<Svc, T, ()>,
    notifier: Notifier<Svc>,
    topic: Topic,
    /// The lossy copy for watchers, on a watched topic.
    copy: Option<WatchCopy<T>>,
}

/// The publisher of a watched topic's lossy copy.
struct WatchCopy<T: Debug + ZeroCopySend + Copy + 'static> {
    publisher: Publisher<Svc, T, ()>,
    service: PubSubFactory<Svc, T, ()>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> WatchCopy<T> {
    /// Sends `sample` to the watchers, if any: without one, the loop pays one look at the
    /// service's subscriber count. The copy overwrites and never waits; a failure is the
    /// watchers' loss alone.
    fn offer(&self, sample: T) {
        if self.service.dynamic_config().number_of_subscribers() > 0 {
            let _ = self.publisher.send_copy(sample);
        }
    }
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Outbox<T> {
    /// Connects subscribers that appeared since the last send (they receive the history) and
    /// wakes them.
    pub fn refresh(&self) {
        use iceoryx2::port::update_connections::UpdateConnections;
        if self.publisher.update_connections().is_ok() {
            let _ = self.notifier.notify();
        }
    }

    /// Publishes `sample` and notifies the listeners.
    pub fn send(&self, sample: T) -> Result<(), IpcError> {
        self.send_quietly(sample)?;
        self.wake();
        Ok(())
    }

    /// Publishes `sample` without waking anyone: for a batch of samples followed by one
    /// [`Outbox::wake`], so receivers wake once per batch instead of once per sample.
    pub fn send_quietly(&self, sample: T) -> Result<(), IpcError> {
        self.publisher.send_copy(sample).map_err(|e| IpcError::port("send on", self.topic.name(), e))?;
        if let Some(copy) = &self.copy {
            copy.offer(sample);
        }
        Ok(())
    }

    /// Wakes the listeners. A failed wake-up is not fatal: the samples are delivered, and
    /// receivers also drain on their next wake.
    pub fn wake(&self) {
        let _ = self.notifier.notify();
    }
}

/// Receives samples on one topic; its listener wakes a WaitSet.
pub struct Inbox<T: Debug + ZeroCopySend + Copy + 'static> {
    reader: Reader<T>,
    listener: Listener<Svc>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Inbox<T> {
    /// The listener to attach to a WaitSet.
    pub fn listener(&self) -> &Listener<Svc> {
        &self.listener
    }

    /// Waits for the publisher's next wake-up, for at most `timeout` (a process that waits on
    /// this inbox alone, without a WaitSet).
    pub fn wait_for_wakeup(&self, timeout: std::time::Duration) {
        let _ = self.listener.timed_wait(|_| {}, timeout);
    }

    /// Consumes the pending wake-ups, so the WaitSet does not wake again for them.
    pub fn drain_events(&self) {
        let _ = self.listener.try_wait(|_| {});
    }

    /// The next sample, copied out of shared memory.
    pub fn receive(&self) -> Result<Option<T>, IpcError> {
        self.reader.receive()
    }

    /// The topic.
    pub fn topic(&self) -> Topic {
        self.reader.topic
    }
}

/// Receives samples on one topic, woken by nothing of its own.
pub struct Reader<T: Debug + ZeroCopySend + Copy + 'static> {
    subscriber: Subscriber<Svc, T, ()>,
    topic: Topic,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Reader<T> {
    /// The next sample, copied out of shared memory.
    pub fn receive(&self) -> Result<Option<T>, IpcError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample)),
            Ok(None) => Ok(None),
            Err(e) => Err(IpcError::port("receive on", self.topic.name(), e)),
        }
    }
}

mod cleanup;
mod error;

pub use cleanup::*;
pub use error::IpcError;
