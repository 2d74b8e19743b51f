//! EMG from an acquisition process on another host (`--emg zenoh:TOPIC`): raw samples of the
//! 8 channels as `std_msgs/msg/Float64MultiArray` on a ROS 2 topic, each message one or more
//! samples in order (8 numbers each), as rmw_zenoh carries them. Zenoh hands each message to
//! a callback on its own thread, which queues its samples (a bounded queue: what overflows is
//! counted); the emg role takes them at its own pace, and a link that goes quiet only makes it
//! wait: the samples come again when the link does. Another type, a malformed message or a
//! duplicate is dropped and counted.

use crate::arm::{decode_float64_multi_array, device_session};
use crate::inbound::{Seen, TopicCounts, attachment_of, type_of_key};
use crate::role::BridgeError;
use crate::ros2::{self, FLOAT64_MULTI_ARRAY, NodeTokenParts};
use acrl_node::device_report::RemoteEmgReport;
use acrl_shared::devices::Ros2ArmParams;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;

/// The channels of a sample (the Myo's eight).
pub const CHANNELS: usize = 8;
/// The samples queued at most: 40 s at the Myo's 200 Hz.
const QUEUE: usize = 8192;
/// The ROS 2 node the emg role announces.
pub const NODE_NAME: &str = "acrl_emg";

/// One raw sample of the channels.
pub type Sample = [f64; CHANNELS];

/// What the callback counts.
#[derive(Debug, Default)]
struct Counts {
    counts: TopicCounts,
    samples: u64,
    seen: Seen,
}

/// The emg role's subscription to the remote samples.
pub struct RemoteEmg {
    session: zenoh::Session,
    _subscriber: Subscriber<()>,
    _tokens: Vec<LivelinessToken>,
    samples: Receiver<Sample>,
    counts: Arc<Mutex<Counts>>,
    topic: String,
    key: String,
}

impl std::fmt::Debug for RemoteEmg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RemoteEmg")
            .field("topic", &self.topic)
            .field("key", &self.key)
            .finish_non_exhaustive()
    }
}

impl RemoteEmg {
    /// Opens the session of `p` and subscribes to `topic`. Call it from a thread of the
    /// kernel's ordinary scheduling: Zenoh's threads, started here, inherit the caller's.
    pub fn open(topic: &str, p: &Ros2ArmParams) -> Result<Self, BridgeError> {
        let z = device_session(p)?;
        let key = ros2::topic_keyexpr(p.domain_id, topic, &FLOAT64_MULTI_ARRAY);
        let (tx, samples) = sync_channel(QUEUE);
        let counts = Arc::new(Mutex::new(Counts::default()));
        let into = Arc::clone(&counts);
        let subscriber = ros2::subscribe_every_type(&z, p.domain_id, topic, move |key, payload, at| {
            take(&mut into.lock().unwrap_or_else(|p| p.into_inner()), &tx, key, payload, at);
        })?;
        let node = NodeTokenParts::of_session(p.domain_id, &z, NODE_NAME);
        let tokens =
            ros2::announce(&z, [node.node_token(), node.subscriber_token(1, topic, &FLOAT64_MULTI_ARRAY)])?;
        Ok(Self {
            session: z,
            _subscriber: subscriber,
            _tokens: tokens,
            samples,
            counts,
            topic: topic.into(),
            key,
        })
    }

    /// The next sample, waiting at most `wait`; `None` if none came (the link is quiet).
    pub fn next(&self, wait: Duration) -> Option<Sample> {
        self.samples.recv_timeout(wait).ok()
    }

    /// Throws away the samples queued (those from before the run's first tick).
    pub fn discard_pending(&self) {
        while self.samples.try_recv().is_ok() {}
    }

    /// Leaves the graph and says what became of the samples.
    pub fn close(self) -> RemoteEmgReport {
        let c = self.counts.lock().unwrap_or_else(|p| p.into_inner());
        let report = RemoteEmgReport {
            topic: self.topic.clone(),
            key: self.key.clone(),
            samples: c.samples,
            refused: c.counts.refused,
            malformed: c.counts.malformed,
            duplicate: c.counts.duplicate,
            overflow: c.counts.overflow,
        };
        drop(c);
        drop(self._tokens);
        let _ = self.session.close().wait();
        report
    }
}

/// Takes one message: its samples queued, or the message counted as dropped.
fn take(c: &mut Counts, tx: &SyncSender<Sample>, key: &str, payload: &[u8], attachment: Option<&[u8]>) {
    if type_of_key(key) != (FLOAT64_MULTI_ARRAY.dds_name, FLOAT64_MULTI_ARRAY.hash) {
        c.counts.refused += 1;
        return;
    }
    let data = decode_float64_multi_array(payload);
    let (Some(data), Some((seq, _, gid))) = (data, attachment.and_then(attachment_of)) else {
        c.counts.malformed += 1;
        return;
    };
    if data.is_empty() || data.len() % CHANNELS != 0 || !data.iter().all(|v| v.is_finite()) {
        c.counts.malformed += 1;
        return;
    }
    if !c.seen.fresh(gid, seq) {
        c.counts.duplicate += 1;
        return;
    }
    c.counts.taken += 1;
    for chunk in data.chunks_exact(CHANNELS) {
        let mut s = [0.0; CHANNELS];
        s.copy_from_slice(chunk);
        match tx.try_send(s) {
            Ok(()) => c.samples += 1,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => c.counts.overflow += 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::encode_float64_multi_array;
    use crate::ros2::attachment;

    #[test]
    fn a_message_of_eight_numbers_a_sample_queues_its_samples_in_order() {
        let (tx, rx) = sync_channel(4);
        let mut c = Counts::default();
        let key = ros2::topic_keyexpr(0, "/emg", &FLOAT64_MULTI_ARRAY);
        let at = |seq| attachment(seq, 0, &[1; 16]).to_bytes().to_vec();
        let mut two = Vec::new();
        encode_float64_multi_array(&mut two, &(0..16).map(f64::from).collect::<Vec<_>>());
        take(&mut c, &tx, &key, &two, Some(&at(1)));
        assert_eq!(rx.try_recv().unwrap()[7], 7.0);
        assert_eq!(rx.try_recv().unwrap()[0], 8.0);
        take(&mut c, &tx, &key, &two, Some(&at(1)));
        let mut seven = Vec::new();
        encode_float64_multi_array(&mut seven, &[1.0; 7]);
        take(&mut c, &tx, &key, &seven, Some(&at(2)));
        take(&mut c, &tx, "0/emg/std_msgs::msg::dds_::Float64MultiArray_/RIHS01_00", &two, Some(&at(3)));
        // Two more messages fill the queue of four.
        take(&mut c, &tx, &key, &two, Some(&at(4)));
        take(&mut c, &tx, &key, &two, Some(&at(5)));
        let n = c.counts;
        assert_eq!((n.taken, n.duplicate, n.malformed, n.refused, n.overflow, c.samples), (3, 1, 1, 1, 0, 6));
    }
}
