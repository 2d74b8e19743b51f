//! A teacher on ROS 2: the presses a ROS 2 node publishes on `/feedback`
//! (`std_msgs/msg/Float64`, the value `r_h`), taken into the run as a person's presses at the
//! keyboard are, while the run's feedback is a person's (`--human keyboard`, or after `acrl
//! swap feedback keyboard`).
//!
//! Zenoh hands each sample to a callback on its own thread, which only queues it (a bounded
//! queue: what overflows is counted); the bridge judges and sends the queue on each turn. Only
//! a well-formed, new press of the topic's type reaches the run: nothing received can name a
//! file or start a process.

use crate::inbound::{Judge, Received, TopicCounts, Verdict};
use crate::ros2::{self, FLOAT64, NodeTokenParts};
use acrl_node::ipc::Reader;
use acrl_node::runtime::presses::Presses;
use acrl_node::runtime::{RoleError, Session};
use acrl_shared::HumanSource;
use acrl_shared::clock::now_ns;
use acrl_shared::messages::{ALL_JOINTS, HumanFeedback, Sources};
use acrl_shared::services::Topic;
use std::collections::HashSet;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TrySendError, sync_channel};
use zenoh::pubsub::Subscriber;

/// The ROS 2 topic of the presses.
pub const FEEDBACK: &str = "/feedback";
/// The presses queued between two turns of the bridge, at most.
const QUEUE: usize = 1024;

/// The bridge's subscription to `/feedback` and its presses into the run.
pub struct RemoteTeacher {
    _subscriber: Subscriber<()>,
    queue: Receiver<Received>,
    overflow: Arc<AtomicU64>,
    judge: Judge,
    presses: Presses,
    sources: Reader<Sources>,
    /// Who gives the run's feedback, as the supervisor last announced.
    human: Option<HumanSource>,
    /// The kinds of refusal already reported in the log, each once.
    reported: HashSet<String>,
    /// The key expression of the topic as the bridge's type has it.
    pub key: String,
}

impl RemoteTeacher {
    /// Subscribes to `/feedback` of every type (so that another type is refused by name, not
    /// silently unmatched) and returns the teacher with the liveliness token of its
    /// subscription.
    pub fn open(
        session: &Session,
        z: &zenoh::Session,
        node: &NodeTokenParts,
    ) -> Result<(Self, String), RoleError> {
        let p = &session.cfg.bridge;
        let key = ros2::topic_keyexpr(p.domain_id, FEEDBACK, &FLOAT64);
        let (tx, queue) = sync_channel(QUEUE);
        let overflow = Arc::new(AtomicU64::new(0));
        let lost = Arc::clone(&overflow);
        let subscriber =
            ros2::subscribe_every_type(z, p.domain_id, FEEDBACK, move |key, payload, attachment| {
                let r = Received {
                    key: key.to_string(),
                    payload: payload.to_vec(),
                    attachment: attachment.map(<[u8]>::to_vec),
                    at_ns: now_ns(),
                    wall_ns: ros2::source_time_ns(),
                };
                if let Err(TrySendError::Full(_)) = tx.try_send(r) {
                    lost.fetch_add(1, Ordering::Relaxed);
                }
            })?;
        let presses = Presses::open(session, 0, 0, HumanFeedback::REMOTE)?;
        let teacher = Self {
            _subscriber: subscriber,
            queue,
            overflow,
            judge: Judge::presses(p.feedback_max_age_ms),
            presses,
            sources: session.ipc.reader(Topic::Sources, 4)?,
            human: None,
            reported: HashSet::new(),
            key,
        };
        Ok((teacher, node.subscriber_token(2, FEEDBACK, &FLOAT64)))
    }

    /// Judges what arrived since the last turn and sends the presses on; returns how many.
    pub fn take(&mut self, counts: &mut TopicCounts) -> Result<u64, RoleError> {
        while let Some(s) = self.sources.receive()? {
            self.human = HumanSource::from_code(s.human_source);
            self.presses.set_generation(s.feedback_generation);
        }
        counts.overflow += self.overflow.swap(0, Ordering::Relaxed);
        let mut sent = 0;
        while let Ok(r) = self.queue.try_recv() {
            match self.judge.judge(&r, counts) {
                Verdict::Press(value) if self.human == Some(HumanSource::Keyboard) => {
                    self.presses.press(value, ALL_JOINTS, r.at_ns)?;
                    counts.taken += 1;
                    tracing::info!("press r_h = {value} from {FEEDBACK} (press {})", counts.taken);
                    sent += 1;
                }
                Verdict::Press(_) => {
                    counts.not_taken += 1;
                    let human = self.human.map_or("unknown", |h| h.name());
                    self.report_once("not_taken", || {
                        format!(
                            "a press on {FEEDBACK} is not taken while the run's feedback is {human}'s: \
                             acrl swap feedback keyboard hands it to a person"
                        )
                    });
                }
                Verdict::Foreign { dds_name, hash } => {
                    self.report_once(&format!("{dds_name}/{hash}"), || {
                        format!(
                            "refused a sample on {FEEDBACK} of type {dds_name} ({hash}): the bridge \
                             takes {} ({})",
                            FLOAT64.dds_name, FLOAT64.hash
                        )
                    });
                }
                Verdict::Malformed(what) => {
                    self.report_once(what, || format!("dropped a sample on {FEEDBACK}: {what}"));
                }
                Verdict::Old { age_ms } => {
                    self.report_once("old", || {
                        format!(
                            "dropped a press on {FEEDBACK} sent {age_ms} ms ago (bridge.feedback_max_age_ms); \
                             are the two hosts' clocks apart?"
                        )
                    });
                }
                Verdict::Duplicate => {}
            }
        }
        Ok(sent)
    }

    fn report_once(&mut self, kind: &str, message: impl FnOnce() -> String) {
        if self.reported.insert(kind.to_string()) {
            tracing::warn!("{}", message());
        }
    }
}
