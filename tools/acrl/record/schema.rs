//! How a pipeline payload is described and encoded in a recording: the [`Recordable`] trait,
//! its implementations for the six data payloads, and the little-endian CDR encoder they use.
//!
//! Each payload is recorded as a ROS 2 message (schema encoding `ros2msg`, message encoding
//! `cdr`), so Foxglove and Lichtblick decode and plot it without plugins. The nested `header`
//! is flattened into `seq`, `t_origin_ns`, `t_pub_ns` and `flags`; every other field keeps its Rust
//! name. The definition text and the encoder of each payload are generated from one field
//! list, so they cannot disagree; the compiler checks that the list names every field of the
//! struct, with the right type and array length.

use acrl_shared::messages::{
    Action, EmgSample, Features, Header, HumanFeedback, JointState, Reward, RoleStatus,
};
use acrl_shared::ros2::cdr::CdrWriter;

/// A fixed-size payload that a recording can store as a ROS 2 message.
pub trait Recordable: Copy {
    /// The ROS 2 message type name used as the MCAP schema name, e.g. "acrl_msgs/msg/JointState".
    const SCHEMA_NAME: &'static str;
    /// The ros2msg definition text (schema encoding "ros2msg"), one field per line, e.g. "uint64 seq\n...".
    const ROS2MSG: &'static str;
    /// Appends this sample's CDR encoding (the 4-byte encapsulation header 00 01 00 00 for
    /// little-endian CDR, then the fields in order, each aligned to its own size relative to the
    /// end of the header) to `out`.
    fn encode_cdr(&self, out: &mut Vec<u8>);
    /// The sample's header (sequence number, origin and publish time).
    fn header(&self) -> &Header;
}

/// The definition lines of the flattened [`Header`], which start every payload's definition.
macro_rules! header_lines {
    () => {
        "uint64 seq\nuint64 t_origin_ns\nuint64 t_pub_ns\nuint32 flags\n"
    };
}

/// Implements [`Recordable`] for a payload from its field list, written as ros2msg lines in
/// the struct's order, after the header: a scalar (`float64 theta;`), a fixed array
/// (`float64[8] raw;`), the first `joints` slots of an array as a sequence
/// (`float64[joints] theta;`, recorded as `float64[] theta`), or the valid entries of the first
/// `blocks` rows of a two-dimensional array, `n_active[b]` of row `b`, as one sequence
/// (`uint32[blocks; n_active] active;`).
macro_rules! recordable {
    ($ty:ident, $schema:literal, { $($kind:ident $([$($shape:tt)+])? $field:ident;)* }) => {
        impl Recordable for $ty {
            const SCHEMA_NAME: &'static str = $schema;
            const ROS2MSG: &'static str = concat!(
                header_lines!(),
                $(stringify!($kind), recordable!(@brackets $($($shape)+)?), " ", stringify!($field), "\n",)*
            );

            fn encode_cdr(&self, out: &mut Vec<u8>) {
                // Fails to compile if the list misses a field of the struct.
                let $ty { header, $($field,)* } = self;
                let mut w = CdrWriter::begin(out);
                w.uint64(header.seq);
                w.uint64(header.t_origin_ns);
                w.uint64(header.t_pub_ns);
                w.uint32(header.flags);
                $(recordable!(@field w, $kind, $field $(, $($shape)+)?);)*
            }

            fn header(&self) -> &Header {
                &self.header
            }
        }
    };
    (@brackets) => { "" };
    (@brackets $len:literal) => { concat!("[", stringify!($len), "]") };
    (@brackets $count:ident) => { "[]" };
    (@brackets $count:ident ; $lens:ident) => { "[]" };
    // A scalar: the writer method of the ros2msg type takes exactly the Rust type.
    (@field $w:ident, $kind:ident, $field:ident) => {
        $w.$kind(*$field);
    };
    // A fixed array: the definition's length must be the Rust array's.
    (@field $w:ident, $kind:ident, $field:ident, $len:literal) => {
        let values: &[_; $len] = $field;
        for v in values {
            $w.$kind(*v);
        }
    };
    // The slots in use of an array, as a sequence.
    (@field $w:ident, $kind:ident, $field:ident, $count:ident) => {
        let used = &$field[..(*$count as usize).min($field.len())];
        $w.sequence_len(used.len());
        for v in used {
            $w.$kind(*v);
        }
    };
    // The valid entries of the rows in use, one sequence.
    (@field $w:ident, $kind:ident, $field:ident, $count:ident ; $lens:ident) => {
        let rows = (*$count as usize).min($field.len());
        let row = |b: usize| &$field[b][..($lens[b] as usize).min($field[b].len())];
        $w.sequence_len((0..rows).map(|b| row(b).len()).sum());
        for b in 0..rows {
            for v in row(b) {
                $w.$kind(*v);
            }
        }
    };
}

recordable!(JointState, "acrl_msgs/msg/JointState", {
    float64[joints] theta;
    float64[joints] target;
    float64[joints] velocity;
    uint32 misses;
    uint32 joints;
});

recordable!(EmgSample, "acrl_msgs/msg/EmgSample", {
    uint64 tick;
    float64[8] raw;
    float64[joints] s_emg;
    uint32 closes_tick;
    uint32 joints;
});

recordable!(Features, "acrl_msgs/msg/Features", {
    float64[joints] theta;
    float64[joints] s_emg;
    float64[joints] u_theta;
    float64[joints] u_emg;
    uint32[blocks; n_active] active;
    uint32[blocks] n_active;
    uint32 joints;
    uint32 blocks;
    uint32 emg_age;
    uint32 reserved;
});

recordable!(Reward, "acrl_msgs/msg/Reward", {
    float64[joints] total;
    float64[joints] env;
    float64[joints] human;
    uint32 presses;
    uint32 source;
    uint32 generation;
    uint32 joints;
});

recordable!(Action, "acrl_msgs/msg/Action", {
    float64[joints] a;
    float64[joints] mu;
    float64[joints] sigma;
    float64[critics] delta;
    float64[joints] h;
    float64[joints] h_known;
    uint32 update;
    uint32 hold;
    uint32 reward_source;
    uint32 reward_generation;
    uint32 joints;
    uint32 critics;
});

recordable!(RoleStatus, "acrl_msgs/msg/RoleStatus", {
    uint64 tick;
    uint32 role;
    uint32 pid;
    uint32 state;
    uint32 generation;
});

recordable!(HumanFeedback, "acrl_msgs/msg/HumanFeedback", {
    uint64 due_tick;
    float64 value;
    uint32 kind;
    uint32 source;
    uint32 generation;
    uint32 joint;
});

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
