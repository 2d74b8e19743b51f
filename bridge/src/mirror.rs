//! `acrl watch --connect`: what a run's dashboard shows, for another host. The bridge carries
//! the lossy copies `acrl watch` reads (joint states, actions, rewards) and the roles'
//! announcements to Zenoh on `acrl/<run>/watch/<topic>/<type name>`, each sample in postcard,
//! and answers `acrl/<run>/config` with the run's resolved configuration. The type name in
//! the key (`acrl::JointState.v3`) is the layout's: a watcher of another build refuses a topic
//! whose type it does not have, naming both. acrl's own key space, beside ROS 2's.
//!
//! The same joint states, actions and rewards go to ROS 2 as well, as the recording has them:
//! `acrl_msgs` messages (CDR, the `ros2/acrl_msgs` package) on `/acrl/joint_state`,
//! `/acrl/action` and `/acrl/reward`, announced as publishers of the bridge's node. The warm-up
//! and end marks are acrl's own and stay out of them.

use crate::role::{BridgeError, client_config};
use crate::ros2::{self, MessageType, NodeTokenParts, acrl_msgs_type};
use acrl_node::ipc::Reader;
use acrl_node::runtime::{RoleError, Session};
use acrl_shared::Config;
use acrl_shared::messages::{Action, JointState, Reward, RoleStatus};
use acrl_shared::ros2::acrl_msgs::Recordable;
use acrl_shared::services::Topic;
use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::cell::Cell;
use std::fmt::Debug;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::time::Duration;
use zenoh::Wait;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::query::Queryable;

/// The announcements held between two turns of the bridge.
const STATUS_BUFFER: usize = 256;
/// The samples a watcher holds between two frames.
const WATCHER_QUEUE: usize = 4096;

/// The key expression of `topic`'s mirror of run `run`, for the type named `type_name`.
pub fn watch_key(run: &str, topic: Topic, type_name: &str) -> String {
    format!("acrl/{run}/watch/{}/{type_name}", topic.name())
}

/// The key expression a run's bridge answers its configuration on.
pub fn config_key(run: &str) -> String {
    format!("acrl/{run}/config")
}

/// The iceoryx2 type name of `T` (its layout's name and version).
fn type_name<T: ZeroCopySend>() -> &'static str {
    // SAFETY: the call only reads the name the derive gave the type.
    unsafe { <T as ZeroCopySend>::type_name() }
}

/// The ROS 2 topic of a watched topic's `acrl_msgs` copy: `/acrl/<topic>`.
pub fn ros2_topic(topic: Topic) -> String {
    format!("/acrl/{}", topic.name())
}

/// Where a topic goes to ROS 2, as its `acrl_msgs` message.
struct Ros2Copy {
    publisher: Publisher<'static>,
    key: String,
    gid: [u8; 16],
    sent: Cell<i64>,
}

/// Publisher entity numbers of the `acrl_msgs` copies in the bridge's node, after its own.
const FIRST_ENTITY: u32 = 10;

/// One topic carried to Zenoh, read from `reader` (the joint states: handed over by the
/// bridge, which reads them already).
struct Mirrored<T: Debug + ZeroCopySend + Copy + 'static> {
    reader: Option<Reader<T>>,
    publisher: Publisher<'static>,
    key: String,
    ros2: Option<Ros2Copy>,
}

impl<T: Debug + ZeroCopySend + Copy + Serialize + Recordable + 'static> Mirrored<T> {
    /// The mirror of `topic`; with `ros2` (the domain and the entity number), its `acrl_msgs`
    /// copy too.
    fn open(
        z: &zenoh::Session,
        run: &str,
        topic: Topic,
        reader: Option<Reader<T>>,
        ros2: Option<(u32, u32)>,
    ) -> Result<Self, BridgeError> {
        let key = watch_key(run, topic, type_name::<T>());
        let publisher = ros2::lossy_publisher(z, &key)?;
        let ros2 = match ros2 {
            Some((domain, entity)) => {
                let key = ros2::topic_keyexpr(domain, &ros2_topic(topic), &acrl_msgs_type::<T>());
                let gid = ros2::gid_of(z.zid().to_le_bytes(), entity);
                Some(Ros2Copy { publisher: ros2::lossy_publisher(z, &key)?, key, gid, sent: Cell::new(0) })
            }
            None => None,
        };
        Ok(Self { reader, publisher, key, ros2 })
    }

    /// Publishes one sample, without waiting for the network.
    fn put(&self, sample: &T) -> Result<(), BridgeError> {
        let bytes = postcard::to_allocvec(sample).unwrap_or_default();
        self.publisher
            .put(bytes)
            .wait()
            .map_err(|e| BridgeError::Publish { key: self.key.clone(), detail: e.to_string() })?;
        match &self.ros2 {
            Some(copy) if sample.header().flags == 0 => {
                let mut cdr = Vec::with_capacity(256);
                sample.encode_cdr(&mut cdr);
                let seq = copy.sent.get() + 1;
                copy.sent.set(seq);
                copy.publisher
                    .put(cdr)
                    .attachment(ros2::attachment(seq, ros2::source_time_ns(), &copy.gid))
                    .wait()
                    .map_err(|e| BridgeError::Publish { key: copy.key.clone(), detail: e.to_string() })
            }
            _ => Ok(()),
        }
    }

    /// Publishes every sample pending on the reader; returns how many.
    fn publish(&mut self) -> Result<u64, RoleError> {
        let mut n = 0;
        while let Some(s) = self.reader.as_ref().map(Reader::receive).transpose()?.flatten() {
            self.put(&s)?;
            n += 1;
        }
        Ok(n)
    }
}

/// The bridge's mirror of the watched topics and its answer to configuration queries.
pub struct Mirror {
    joints: Mirrored<JointState>,
    actions: Mirrored<Action>,
    rewards: Mirrored<Reward>,
    status: Mirrored<RoleStatus>,
    _config: Queryable<()>,
}

impl Mirror {
    /// The ROS 2 topics of the `acrl_msgs` copies, each with its type and publisher entity.
    fn ros2_copies() -> [(Topic, MessageType, u32); 3] {
        [
            (Topic::JointState, acrl_msgs_type::<JointState>(), FIRST_ENTITY),
            (Topic::Action, acrl_msgs_type::<Action>(), FIRST_ENTITY + 1),
            (Topic::Reward, acrl_msgs_type::<Reward>(), FIRST_ENTITY + 2),
        ]
    }

    /// The liveliness tokens of the `acrl_msgs` publishers, for the bridge's node to announce.
    pub fn tokens(node: &NodeTokenParts) -> Vec<String> {
        Self::ros2_copies()
            .iter()
            .map(|(topic, ty, entity)| node.publisher_token(*entity, &ros2_topic(*topic), ty))
            .collect()
    }

    /// Opens the watch copies of the run of `session` and declares their publishers, with
    /// `acrl_msgs` copies too if `ros2`.
    pub fn open(session: &Session, z: &zenoh::Session, ros2: bool) -> Result<Self, RoleError> {
        let (ipc, run, domain) = (&session.ipc, session.ipc.run(), session.cfg.bridge.domain_id);
        let key = config_key(run);
        let (toml, reply_key) = (session.cfg.to_toml(), key.clone());
        let config = z
            .declare_queryable(key.clone())
            .callback(move |query| {
                let _ = query.reply(reply_key.clone(), toml.clone()).wait();
            })
            .wait()
            .map_err(|e| BridgeError::Declare { what: "the queryable", key, detail: e.to_string() })?;
        let [joints, actions, rewards] =
            Self::ros2_copies().map(|(_, _, entity)| ros2.then_some((domain, entity)));
        Ok(Self {
            joints: Mirrored::open(z, run, Topic::JointState, None, joints)?,
            actions: Mirrored::open(z, run, Topic::Action, Some(ipc.watch_reader(Topic::Action)?), actions)?,
            rewards: Mirrored::open(z, run, Topic::Reward, Some(ipc.watch_reader(Topic::Reward)?), rewards)?,
            status: Mirrored::open(
                z,
                run,
                Topic::Status,
                Some(ipc.reader(Topic::Status, STATUS_BUFFER)?),
                None,
            )?,
            _config: config,
        })
    }

    /// Publishes the actions, rewards and announcements that arrived since the last turn.
    pub fn publish(&mut self) -> Result<(), RoleError> {
        self.actions.publish()?;
        self.rewards.publish()?;
        self.status.publish()?;
        Ok(())
    }

    /// Publishes a joint state the bridge took (the warm-up and end marks included: a watcher
    /// sees the end of the run by its mark).
    pub fn joint_state(&self, js: &JointState) -> Result<(), BridgeError> {
        self.joints.put(js)
    }
}

/// A sample a watcher took from a run's mirror.
#[derive(Debug, Clone, Copy)]
pub enum Watched {
    Joint(JointState),
    Action(Action),
    Reward(Reward),
    Status(RoleStatus),
}

/// Why a watcher cannot watch a run on another host.
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    #[error(transparent)]
    Zenoh(#[from] BridgeError),
    /// No bridge answered for the run's configuration.
    #[error(
        "no run {run} answered through {endpoint} within {waited:?}: is its bridge on (acrl run --zenoh)?"
    )]
    NoRun { run: String, endpoint: String, waited: Duration },
    /// Its configuration does not load in this build.
    #[error("run {run}: its configuration does not load here (another acrl version?): {detail}")]
    Config { run: String, detail: String },
}

/// A watcher of a run on another host: its configuration and its samples as they come.
pub struct Watcher {
    session: zenoh::Session,
    _subscriber: Subscriber<()>,
    /// The samples, in the order they came (what overflows a slow screen is dropped).
    pub samples: Receiver<Watched>,
    /// The run's configuration.
    pub cfg: Config,
}

/// Decodes a sample of a topic with `T`'s type name; `None` for another type (or garbage).
fn decode<T: ZeroCopySend + DeserializeOwned>(type_in_key: &str, payload: &[u8]) -> Option<T> {
    (type_in_key == type_name::<T>()).then(|| postcard::from_bytes(payload).ok()).flatten()
}

impl Watcher {
    /// Joins the Zenoh network at `endpoint`, asks run `run`'s configuration (for at most
    /// `patience`) and subscribes to its mirror.
    pub fn open(endpoint: &str, run: &str, patience: Duration) -> Result<Self, WatchError> {
        let z = zenoh::open(client_config(endpoint)?).wait().map_err(|e| BridgeError::Open(e.to_string()))?;
        let text = ask_config(&z, run, patience).ok_or_else(|| WatchError::NoRun {
            run: run.to_string(),
            endpoint: endpoint.to_string(),
            waited: patience,
        })?;
        let cfg = Config::from_resolved(&text, &config_key(run))
            .map_err(|e| WatchError::Config { run: run.to_string(), detail: e.to_string() })?;
        let (tx, samples) = sync_channel(WATCHER_QUEUE);
        let every = format!("acrl/{run}/watch/**");
        let subscriber = z
            .declare_subscriber(every.clone())
            .callback(move |sample| take(&tx, sample.key_expr().as_str(), &sample.payload().to_bytes()))
            .wait()
            .map_err(|e| BridgeError::Declare {
                what: "the subscriber",
                key: every,
                detail: e.to_string(),
            })?;
        Ok(Self { session: z, _subscriber: subscriber, samples, cfg })
    }

    /// Leaves the network.
    pub fn close(self) {
        let _ = self.session.close().wait();
    }
}

/// Queues one mirrored sample; one of a type this build does not have is refused, the first
/// of each topic named in the log.
fn take(tx: &SyncSender<Watched>, key: &str, payload: &[u8]) {
    let mut parts = key.rsplitn(3, '/');
    let (type_in_key, topic) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let watched = if topic == Topic::JointState.name() {
        decode(type_in_key, payload).map(Watched::Joint)
    } else if topic == Topic::Action.name() {
        decode(type_in_key, payload).map(Watched::Action)
    } else if topic == Topic::Reward.name() {
        decode(type_in_key, payload).map(Watched::Reward)
    } else if topic == Topic::Status.name() {
        decode(type_in_key, payload).map(Watched::Status)
    } else {
        None
    };
    match watched {
        Some(w) => match tx.try_send(w) {
            Ok(()) | Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {}
        },
        None => refused(topic, type_in_key),
    }
}

/// Says once per topic that its samples are of a type this build does not read.
fn refused(topic: &str, type_in_key: &str) {
    static SAID: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let mut said = SAID.lock().unwrap_or_else(|p| p.into_inner());
    if !said.iter().any(|t| t == topic) {
        said.push(topic.to_string());
        tracing::warn!("{topic}: refused samples of {type_in_key}: this build reads another layout");
    }
}

/// The run's configuration as its bridge answers it, asking until it does or `patience` has
/// passed.
fn ask_config(z: &zenoh::Session, run: &str, patience: Duration) -> Option<String> {
    let until = std::time::Instant::now() + patience;
    while std::time::Instant::now() < until {
        let asked = std::time::Instant::now();
        if let Ok(replies) = z.get(config_key(run)).timeout(Duration::from_millis(500)).wait() {
            while let Ok(reply) = replies.recv() {
                if let Ok(sample) = reply.result()
                    && let Ok(text) = String::from_utf8(sample.payload().to_bytes().to_vec())
                {
                    return Some(text);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(500).saturating_sub(asked.elapsed()));
    }
    None
}
