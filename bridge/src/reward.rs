//! A reward source on ROS 2 (`acrl run --reward ros2:NAMESPACE`): a node of the run, on the role
//! runtime like every reward node, that hands each tick's joint state to a ROS 2 node as
//! `acrl_msgs/msg/JointState` on `NAMESPACE/joint_state` and takes that node's
//! `acrl_msgs/msg/Reward` for the tick from `NAMESPACE/reward`, matched by `seq`.
//!
//! The runtime gives the guarantees of docs/nodes.md: one reward per tick, in order, and a
//! restarted relay goes on from its saved tick. The ROS 2 node need keep none of them: a reply
//! for a tick already rewarded, a second reply for a tick, one of another type, joint count or
//! shape is dropped and counted. While it waits, the relay offers the tick again every
//! quarter second, so a ROS 2 node that starts (or restarts) late still sees it. In lockstep
//! the run waits for the reply as long as it takes; in realtime as long as the learner waits
//! for a late reward, after which the tick goes without one (counted `late`).

use crate::arm::device_session;
use crate::inbound::{Seen, TopicCounts, attachment_of, type_of_key};
use crate::role::BridgeError;
use crate::ros2::{self, MessageType, NodeTokenParts, acrl_msgs_type};
use acrl_node::runtime::{Emit, Ready, RoleError, Tick, TickRole, Wiring};
use acrl_shared::clock::now_ns;
use acrl_shared::devices::Ros2ArmParams;
use acrl_shared::messages::{HumanFeedback, JointState, Reward};
use acrl_shared::ros2::acrl_msgs::{Recordable, decode_reward};
use acrl_shared::services::Topic;
use serde::{Deserialize, Serialize};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, MutexGuard};
use tracing::warn;
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};

/// The ROS 2 node the relay announces.
pub const NODE_NAME: &str = "acrl_reward";
/// The namespace of the two topics unless `--reward ros2:NAMESPACE` names one.
pub const DEFAULT_NAMESPACE: &str = "/acrl_reward";
/// How often a tick still unanswered is offered again.
const OFFER_AGAIN_NS: u64 = 250_000_000;
/// How often the relay looks for the reply while it waits.
const POLL_NS: u64 = 500_000;
/// Replies kept for ticks not yet stepped, at most.
const AHEAD: usize = 4096;

/// `acrl_msgs/msg/JointState`, what the relay offers.
pub const ACRL_JOINT_STATE: MessageType = acrl_msgs_type::<JointState>();
/// `acrl_msgs/msg/Reward`, what it takes.
pub const ACRL_REWARD: MessageType = acrl_msgs_type::<Reward>();

/// The topics of a namespace: the ticks offered, the rewards taken.
pub fn topics(namespace: &str) -> (String, String) {
    let ns = namespace.trim_end_matches('/');
    (format!("{ns}/joint_state"), format!("{ns}/reward"))
}

/// What the subscription's callback keeps: the replies by tick, and what it dropped.
#[derive(Debug, Default)]
struct Replies {
    by_tick: BTreeMap<u64, Reward>,
    /// The next tick the relay will step: a reply for an earlier one is old.
    wanted_from: u64,
    counts: TopicCounts,
    seen: Seen,
    /// Whether a reply of another type has been named in the log.
    foreign_said: bool,
}

fn lock(r: &Mutex<Replies>) -> MutexGuard<'_, Replies> {
    r.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The relay's Zenoh session: the publisher of the ticks and the subscription to the rewards.
pub struct RewardLink {
    session: zenoh::Session,
    ticks: Publisher<'static>,
    _subscriber: Subscriber<()>,
    _tokens: Vec<LivelinessToken>,
    replies: Arc<Mutex<Replies>>,
    ticks_key: String,
    reward_key: String,
    gid: [u8; 16],
    offered: Cell<i64>,
}

impl RewardLink {
    /// Opens the session of `p`, announces the node with its publisher and subscription in
    /// `namespace`, for a run of `joints` joints. Call it from a thread of the kernel's
    /// ordinary scheduling: Zenoh's threads, started here, inherit the caller's.
    pub fn open(namespace: &str, joints: u32, p: &Ros2ArmParams) -> Result<Self, BridgeError> {
        let z = device_session(p)?;
        let (ticks_topic, reward_topic) = topics(namespace);
        let ticks_key = ros2::topic_keyexpr(p.domain_id, &ticks_topic, &ACRL_JOINT_STATE);
        let reward_key = ros2::topic_keyexpr(p.domain_id, &reward_topic, &ACRL_REWARD);
        let ticks = z.declare_publisher(ticks_key.clone()).wait().map_err(|e| BridgeError::Declare {
            what: "the publisher",
            key: ticks_key.clone(),
            detail: e.to_string(),
        })?;
        let replies = Arc::new(Mutex::new(Replies::default()));
        let into = Arc::clone(&replies);
        let subscriber =
            ros2::subscribe_every_type(&z, p.domain_id, &reward_topic, move |key, payload, at| {
                take(&mut lock(&into), joints, key, payload, at);
            })?;
        let node = NodeTokenParts::of_session(p.domain_id, &z, NODE_NAME);
        let tokens = ros2::announce(
            &z,
            [
                node.node_token(),
                node.publisher_token(1, &ticks_topic, &ACRL_JOINT_STATE),
                node.subscriber_token(2, &reward_topic, &ACRL_REWARD),
            ],
        )?;
        let gid = ros2::gid_of(z.zid().to_le_bytes(), 1);
        Ok(Self {
            session: z,
            ticks,
            _subscriber: subscriber,
            _tokens: tokens,
            replies,
            ticks_key,
            reward_key,
            gid,
            offered: Cell::new(0),
        })
    }

    /// Offers tick `js` to the ROS 2 node.
    fn offer(&self, js: &JointState) -> Result<(), BridgeError> {
        let mut payload = Vec::with_capacity(160);
        js.encode_cdr(&mut payload);
        let seq = self.offered.get() + 1;
        self.offered.set(seq);
        self.ticks
            .put(payload)
            .attachment(ros2::attachment(seq, ros2::source_time_ns(), &self.gid))
            .wait()
            .map_err(|e| BridgeError::Publish { key: self.ticks_key.clone(), detail: e.to_string() })
    }

    /// Whether the reply for tick `k` has come.
    fn has(&self, k: u64) -> bool {
        lock(&self.replies).by_tick.contains_key(&k)
    }

    /// The reply for tick `k`, if it came; every reply up to `k` is dropped, and a later
    /// reply for them is old.
    fn take(&self, k: u64) -> Option<Reward> {
        let mut r = lock(&self.replies);
        let reply = r.by_tick.remove(&k);
        r.by_tick.retain(|&t, _| t > k);
        r.wanted_from = k + 1;
        reply
    }

    fn counts(&self) -> TopicCounts {
        lock(&self.replies).counts
    }
}

impl Drop for RewardLink {
    fn drop(&mut self) {
        let _ = self.session.close().wait();
    }
}

/// Takes one reply, or counts it as dropped.
fn take(r: &mut Replies, joints: u32, key: &str, payload: &[u8], attachment: Option<&[u8]>) {
    let (dds_name, hash) = type_of_key(key);
    if (dds_name, hash) != (ACRL_REWARD.dds_name, ACRL_REWARD.hash) {
        r.counts.refused += 1;
        if !std::mem::replace(&mut r.foreign_said, true) {
            warn!(
                "refused a reward of type {dds_name} ({hash}) on {key}: the relay takes \
                 acrl_msgs/msg/Reward ({}) only",
                ACRL_REWARD.hash
            );
        }
        return;
    }
    let (Some(reward), Some((seq, _, gid))) = (decode_reward(payload), attachment.and_then(attachment_of))
    else {
        r.counts.malformed += 1;
        return;
    };
    if reward.joints != joints {
        r.counts.malformed += 1;
        return;
    }
    if !r.seen.fresh(gid, seq) {
        r.counts.duplicate += 1;
        return;
    }
    let k = reward.header.seq;
    if k < r.wanted_from {
        r.counts.old += 1;
    } else if r.by_tick.contains_key(&k) {
        r.counts.duplicate += 1;
    } else if r.by_tick.len() >= AHEAD {
        r.counts.overflow += 1;
    } else {
        r.counts.taken += 1;
        r.by_tick.insert(k, reward);
    }
}

/// What a restarted relay goes on from.
#[derive(Debug, Default, Serialize, Deserialize)]
pub struct RelayState {
    /// Ticks rewarded from a reply.
    pub rewarded: u64,
    /// Ticks of a realtime run whose reply had not come by their deadline.
    pub late: u64,
}

/// What the relay reports at the end (`results/reward.json`).
#[derive(Debug, Serialize)]
pub struct RelayResults {
    pub namespace: String,
    /// The key expressions of the ticks offered and of the rewards taken.
    pub joint_state_key: String,
    pub reward_key: String,
    pub rewarded: u64,
    pub late: u64,
    /// What became of the replies, this process's.
    pub replies: TopicCounts,
}

/// The relay as a reward role.
pub struct Ros2Reward {
    namespace: String,
    params: Ros2ArmParams,
    joints: u32,
    generation: u32,
    /// In realtime, how long after its joint state a tick waits for its reply: the learner's
    /// grace, after which a reward would come too late to be learned from.
    grace_ns: Option<u64>,
    link: Option<RewardLink>,
    /// The tick last offered and when.
    offered: Cell<Option<(u64, u64)>>,
}

impl Ros2Reward {
    /// The relay of a run of configuration `cfg`, process generation `generation`, to the
    /// ROS 2 node on `namespace`.
    pub fn new(cfg: &acrl_shared::Config, generation: u32, namespace: &str) -> Self {
        let realtime = cfg.run.mode == acrl_shared::Mode::Realtime;
        Self {
            namespace: namespace.to_string(),
            params: cfg.devices.ros2.clone(),
            joints: cfg.joint_count() as u32,
            generation,
            grace_ns: realtime.then(|| acrl_shared::world::reward_grace_ns(cfg)),
            link: None,
            offered: Cell::new(None),
        }
    }

    fn link(&self) -> &RewardLink {
        self.link.as_ref().expect("opened before the first tick")
    }
}

impl TickRole for Ros2Reward {
    type Ticks = JointState;
    type Reads = HumanFeedback;
    type Out = Reward;
    type State = RelayState;
    type Results = RelayResults;
    const OUT: Topic = Topic::Reward;

    fn wiring(&self) -> Wiring {
        Wiring::on_the_path(Topic::JointState, Topic::Feedback)
    }

    fn fresh(&self) -> RelayState {
        RelayState::default()
    }

    fn open(&mut self, _st: &RelayState) -> Result<(), RoleError> {
        let (ns, joints, p) = (self.namespace.clone(), self.joints, self.params.clone());
        let opened = std::thread::spawn(move || {
            acrl_node::rt::leave();
            RewardLink::open(&ns, joints, &p)
        })
        .join()
        .map_err(|_| RoleError::Usage("the Zenoh thread panicked".into()))?;
        self.link = Some(opened?);
        Ok(())
    }

    /// Offers the tick (again every quarter second) until its reply has come, or in realtime
    /// the learner's grace has passed.
    fn ready(&self, _st: &RelayState, tick: &Tick<JointState>) -> Ready {
        let link = self.link();
        if link.has(tick.k) {
            return Ready::Now;
        }
        let now = now_ns();
        let due = match self.offered.get() {
            Some((k, at)) => k != tick.k || now >= at + OFFER_AGAIN_NS,
            None => true,
        };
        if due {
            if let Err(e) = link.offer(&tick.sample) {
                warn!("{e}");
            }
            self.offered.set(Some((tick.k, now)));
        }
        match self.grace_ns {
            Some(d) => Ready::Wait(Some((now + POLL_NS).min(tick.arrived_ns + d))),
            None => Ready::Wait(Some(now + POLL_NS)),
        }
    }

    fn step(
        &mut self,
        st: &mut RelayState,
        tick: &Tick<JointState>,
        out: &mut Emit<'_, Reward>,
    ) -> Result<(), RoleError> {
        let Some(reply) = self.link().take(tick.k) else {
            st.late += 1;
            return Ok(());
        };
        st.rewarded += 1;
        out.send(Reward {
            header: tick.header(),
            source: Reward::EXTERNAL_SOURCE,
            generation: self.generation,
            ..reply
        })
    }

    fn finish(&mut self, st: &RelayState) -> RelayResults {
        let (joint_state_key, reward_key, replies) = match &self.link {
            Some(l) => (l.ticks_key.clone(), l.reward_key.clone(), l.counts()),
            None => Default::default(),
        };
        RelayResults {
            namespace: self.namespace.clone(),
            joint_state_key,
            reward_key,
            rewarded: st.rewarded,
            late: st.late,
            replies,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::attachment;

    fn reply(seq: u64, joints: u32) -> Vec<u8> {
        let mut r = Reward { joints, ..Reward::default() };
        r.header.seq = seq;
        r.total[0] = -0.5;
        let mut out = Vec::new();
        r.encode_cdr(&mut out);
        out
    }

    #[test]
    fn one_reply_per_tick_is_kept_and_the_rest_counted() {
        let key = ros2::topic_keyexpr(0, "/acrl_reward/reward", &ACRL_REWARD);
        let at = |n| attachment(n, 0, &[3; 16]).to_bytes().to_vec();
        let mut r = Replies { wanted_from: 5, ..Replies::default() };
        take(&mut r, 1, &key, &reply(5, 1), Some(&at(1)));
        take(&mut r, 1, &key, &reply(5, 1), Some(&at(1))); // delivered twice
        take(&mut r, 1, &key, &reply(5, 1), Some(&at(2))); // a second reply for tick 5
        take(&mut r, 1, &key, &reply(4, 1), Some(&at(3))); // a tick already rewarded
        take(&mut r, 1, &key, &reply(6, 2), Some(&at(4))); // another joint count
        take(&mut r, 1, &key, &reply(6, 1), None); // no attachment
        take(
            &mut r,
            1,
            "0/acrl_reward/reward/std_msgs::msg::dds_::Float64_/RIHS01_70",
            &[0; 12],
            Some(&at(5)),
        );
        take(&mut r, 1, &key, &reply(7, 1), Some(&at(6)));
        let c = r.counts;
        assert_eq!((c.taken, c.duplicate, c.old, c.malformed, c.refused), (2, 2, 1, 2, 1));
        assert_eq!(r.by_tick.keys().copied().collect::<Vec<_>>(), [5, 7]);
        assert_eq!(r.by_tick[&5].total[0], -0.5);
    }

    #[test]
    fn the_topics_are_under_the_namespace() {
        assert_eq!(topics("/shaping/"), ("/shaping/joint_state".into(), "/shaping/reward".into()));
        let key = ros2::topic_keyexpr(0, &topics(DEFAULT_NAMESPACE).1, &ACRL_REWARD);
        assert!(key.starts_with("0/acrl_reward/reward/acrl_msgs::msg::dds_::Reward_/RIHS01_be63"), "{key}");
    }
}
