//! The recording's own message beside the payloads: the gap that says samples were lost.
//! The payloads' schemas and encoders are [`acrl_shared::ros2::acrl_msgs`], which the bridge
//! to Zenoh shares.

pub use acrl_shared::ros2::acrl_msgs::Recordable;
use acrl_shared::ros2::cdr::CdrWriter;

/// The schema name of the messages on [`GAPS_TOPIC`](super::writer::GAPS_TOPIC).
pub const GAP_SCHEMA_NAME: &str = "acrl_msgs/msg/RecordingGap";

/// The definition of a gap message: the topic that lost samples (without the slash), the first
/// and last missing sequence numbers, how many that is, and the recording's total so far.
pub const GAP_ROS2MSG: &str =
    "string topic\nuint64 first_missing\nuint64 last_missing\nuint64 missing\nuint64 dropped_total\n";

/// Appends the CDR encoding of a gap message (see [`GAP_ROS2MSG`]) to `out`.
pub(crate) fn encode_gap(out: &mut Vec<u8>, topic: &str, first: u64, last: u64, missing: u64, total: u64) {
    let mut w = CdrWriter::begin(out);
    w.string(topic);
    w.uint64(first);
    w.uint64(last);
    w.uint64(missing);
    w.uint64(total);
}
