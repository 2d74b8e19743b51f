//! The run's log lines on ROS 2's `/rosout` (`rcl_interfaces/msg/Log`), as the recording has
//! them: the bridge follows the roles' and the supervisor's log files (`logs/*.log`) and
//! publishes each complete line as it is written, its role the logger's name. How far each file
//! has been published is the bridge's state, so a restarted bridge goes on from there.

use crate::role::BridgeError;
use crate::ros2::{self, LOG};
use acrl_node::log_line::{Level, parse_line};
use acrl_node::logtail::LogTail;
use acrl_shared::clock::now_ns;
use acrl_shared::ros2::standard::{LogMessage, encode_log};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};
use zenoh::Wait;
use zenoh::pubsub::Publisher;

/// The ROS 2 topic of the log lines.
pub const ROSOUT: &str = "/rosout";
/// The publisher's entity number within the bridge's node.
pub const ENTITY: u32 = 4;
/// How often the log files are looked at.
const POLL_EVERY_NS: u64 = 200_000_000;

/// The bridge's publisher of `/rosout`.
pub struct RosOut {
    tail: LogTail,
    publisher: Publisher<'static>,
    pub key: String,
    gid: [u8; 16],
    polled_ns: u64,
    buf: Vec<u8>,
}

impl RosOut {
    /// Follows the log files of `logs` from `offsets` and declares the publisher (the caller
    /// announces it in the graph, entity [`ENTITY`]).
    pub fn open(
        z: &zenoh::Session,
        domain: u32,
        logs: &Path,
        offsets: &BTreeMap<String, u64>,
    ) -> Result<Self, BridgeError> {
        let key = ros2::topic_keyexpr(domain, ROSOUT, &LOG);
        let publisher = ros2::lossy_publisher(z, &key)?;
        Ok(Self {
            tail: LogTail::new(logs, offsets),
            publisher,
            key,
            gid: ros2::gid_of(z.zid().to_le_bytes(), ENTITY),
            polled_ns: 0,
            buf: Vec::with_capacity(512),
        })
    }

    /// Publishes the lines written since the last look, unless it looked less than
    /// [`POLL_EVERY_NS`] ago and `now` is false; counts them in `published` and keeps the
    /// files' offsets in `offsets`. A line that is not a log line (a user's program printing)
    /// is an info line of its file's role, stamped now.
    pub fn publish(
        &mut self,
        published: &mut u64,
        offsets: &mut BTreeMap<String, u64>,
        now: bool,
    ) -> Result<(), BridgeError> {
        let t = now_ns();
        if !now && t.saturating_sub(self.polled_ns) < POLL_EVERY_NS {
            return Ok(());
        }
        self.polled_ns = t;
        let (publisher, buf, gid, key) = (&self.publisher, &mut self.buf, self.gid, &self.key);
        let mut failed = None;
        self.tail.poll(|file, text| {
            let wall = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default().as_nanos() as u64;
            let parsed = parse_line(text);
            let (stamp_ns, level, name, msg) = match &parsed {
                Some(l) => (l.stamp_ns, l.level, l.name.as_str(), l.message.as_str()),
                None => (wall, Level::Info, file, text),
            };
            let log =
                LogMessage { stamp_ns, level: level.rosout(), name, msg, file: "", function: "", line: 0 };
            buf.clear();
            encode_log(buf, &log);
            let sent = publisher
                .put(buf.as_slice())
                .attachment(ros2::attachment(*published as i64 + 1, wall as i64, &gid))
                .wait();
            match sent {
                Ok(()) => *published += 1,
                Err(e) => {
                    failed.get_or_insert(BridgeError::Publish { key: key.clone(), detail: e.to_string() });
                }
            }
        });
        *offsets = self.tail.offsets();
        failed.map_or(Ok(()), Err)
    }
}
