//! acrl's own payloads as ROS 2 messages (`acrl_msgs`, the package in `ros2/acrl_msgs`): the
//! [`Recordable`] trait and its implementations for the seven payloads, which the recording
//! stores (schema encoding `ros2msg`, message encoding `cdr`) and the bridge to Zenoh publishes.
//!
//! The nested `header` is flattened into `seq`, `t_origin_ns`, `t_pub_ns` and `flags`; every
//! other field keeps its Rust name. The definition text and the encoder of each payload are
//! generated from one field list, so they cannot disagree; the compiler checks that the list
//! names every field of the struct, with the right type and array length.

use super::cdr::{CdrReader, CdrWriter};
use crate::messages::{Action, EmgSample, Features, Header, HumanFeedback, JointState, Reward, RoleStatus};

/// A fixed-size payload that a recording can store as a ROS 2 message.
pub trait Recordable: Copy {
    /// The ROS 2 message type name used as the MCAP schema name, e.g. "acrl_msgs/msg/JointState".
    const SCHEMA_NAME: &'static str;
    /// The ros2msg definition text (schema encoding "ros2msg"), one field per line, e.g. "uint64 seq\n...".
    const ROS2MSG: &'static str;
    /// Its type description hash (REP 2011), as rmw_zenoh puts it in a topic's key expression.
    const TYPE_HASH: &'static str;
    /// Its DDS type name, as rmw_zenoh puts it there, e.g. `acrl_msgs::msg::dds_::JointState_`.
    const DDS_NAME: &'static str;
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
    ($ty:ident, $schema:literal, $hash:literal, { $($kind:ident $([$($shape:tt)+])? $field:ident;)* }) => {
        impl Recordable for $ty {
            const SCHEMA_NAME: &'static str = $schema;
            const TYPE_HASH: &'static str = $hash;
            const DDS_NAME: &'static str = concat!("acrl_msgs::msg::dds_::", stringify!($ty), "_");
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

recordable!(JointState, "acrl_msgs/msg/JointState", "RIHS01_195e64c6c9685bae4b04f928eb7edcb5869a7e6c4cfd1a8d191cc91f86f24780", {
    float64[joints] theta;
    float64[joints] target;
    float64[joints] velocity;
    uint32 misses;
    uint32 joints;
});

recordable!(EmgSample, "acrl_msgs/msg/EmgSample", "RIHS01_ccc68be463570cbf68869ffe14f8c98e08a620e25914f7cedc182446fd9fdec2", {
    uint64 tick;
    float64[8] raw;
    float64[joints] s_emg;
    uint32 closes_tick;
    uint32 joints;
});

recordable!(Features, "acrl_msgs/msg/Features", "RIHS01_08e25ff15d7d0f5db1f42f1bf45839a226813bb367d6555b53ed4bae00585820", {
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

recordable!(Reward, "acrl_msgs/msg/Reward", "RIHS01_be63c6a9697b503b7a0a21d7185db12dc007df09bf1fc8aedf38f9bda1390669", {
    float64[joints] total;
    float64[joints] env;
    float64[joints] human;
    uint32 presses;
    uint32 source;
    uint32 generation;
    uint32 joints;
});

recordable!(Action, "acrl_msgs/msg/Action", "RIHS01_6d047e385a4c3e96ef5e95d156b64acf2beb286c66b92aefa2f2bddc630149d7", {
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

recordable!(RoleStatus, "acrl_msgs/msg/RoleStatus", "RIHS01_7b4a50ae3e87694adf53a816de73bca43dc2f20f02ea623891b091917e80897d", {
    uint64 tick;
    uint32 role;
    uint32 pid;
    uint32 state;
    uint32 generation;
});

recordable!(HumanFeedback, "acrl_msgs/msg/HumanFeedback", "RIHS01_e485c8b14c1009c83061d3ba4abeb455d407e2344e5919c7ea1e9f62b04f141e", {
    uint64 due_tick;
    float64 value;
    uint32 kind;
    uint32 source;
    uint32 generation;
    uint32 joint;
});

/// Reads a `Reward` from its CDR encoding (a reward source's on ROS 2), the sequences into the
/// first slots; `None` if it is not one: short, garbled, or with sequences of other lengths
/// than its `joints` or longer than [`MAX_JOINTS`](crate::messages::MAX_JOINTS).
pub fn decode_reward(message: &[u8]) -> Option<Reward> {
    let mut r = CdrReader::begin(message)?;
    let header = Header {
        seq: r.uint64()?,
        t_origin_ns: r.uint64()?,
        t_pub_ns: r.uint64()?,
        flags: r.uint32()?,
        ..Header::default()
    };
    let mut out = Reward { header, ..Reward::default() };
    let mut lengths = [0usize; 3];
    for (slots, len) in [&mut out.total, &mut out.env, &mut out.human].into_iter().zip(&mut lengths) {
        *len = r.sequence_len(8)?;
        for slot in slots.get_mut(..*len)? {
            *slot = r.float64()?;
        }
    }
    (out.presses, out.source, out.generation, out.joints) =
        (r.uint32()?, r.uint32()?, r.uint32()?, r.uint32()?);
    lengths.iter().all(|&n| n == out.joints as usize).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hiroz_schema::{
        FieldDescription, FieldTypeDescription, TypeDescription, TypeDescriptionMsg, TypeId, calculate_hash,
    };

    /// REP 2011's hash of a definition of primitives, fixed arrays and unbounded sequences.
    fn rihs01(name: &str, ros2msg: &str) -> String {
        let fields = ros2msg
            .lines()
            .map(|line| {
                let (ty, field) = line.split_once(' ').expect("a type and a name");
                let (base, shape) = ty.split_once('[').map_or((ty, None), |(b, s)| (b, Some(s)));
                let id = match base {
                    "uint32" => TypeId::UINT32,
                    "uint64" => TypeId::UINT64,
                    "float64" => TypeId::FLOAT64,
                    other => panic!("no type id for {other}"),
                };
                let field_type = match shape.map(|s| s.trim_end_matches(']')) {
                    None => FieldTypeDescription::primitive(id),
                    Some("") => FieldTypeDescription::primitive(id + 144),
                    Some(n) => FieldTypeDescription::array(id + 48, n.parse().expect("a length")),
                };
                FieldDescription { name: field.into(), field_type, default_value: String::new() }
            })
            .collect();
        let type_description = TypeDescription { type_name: name.into(), fields };
        calculate_hash(&TypeDescriptionMsg { type_description, referenced_type_descriptions: vec![] })
            .to_rihs_string()
    }

    fn hash_is_of_its_definition<T: Recordable>() {
        assert_eq!(rihs01(T::SCHEMA_NAME, T::ROS2MSG), T::TYPE_HASH, "{}", T::SCHEMA_NAME);
    }

    #[test]
    fn each_type_hash_is_rep_2011s_of_its_definition() {
        hash_is_of_its_definition::<JointState>();
        hash_is_of_its_definition::<EmgSample>();
        hash_is_of_its_definition::<Features>();
        hash_is_of_its_definition::<Reward>();
        hash_is_of_its_definition::<Action>();
        hash_is_of_its_definition::<RoleStatus>();
        hash_is_of_its_definition::<HumanFeedback>();
    }

    #[test]
    fn a_reward_reads_back_as_it_was_written_and_a_garbled_one_is_refused() {
        let mut r = Reward { joints: 2, presses: 3, source: 100, generation: 4, ..Reward::default() };
        r.header = Header::new(17, 5, 6).with_flags(Header::WARMUP);
        (r.total[1], r.env[1], r.human[0]) = (-0.25, 1.5, f64::NAN);
        let mut out = Vec::new();
        r.encode_cdr(&mut out);
        let back = decode_reward(&out).expect("a reward");
        assert_eq!(
            (back.header, back.joints, back.presses, back.source, back.generation),
            (r.header, 2, 3, 100, 4)
        );
        assert_eq!((back.total[1], back.env[1], back.total[2]), (-0.25, 1.5, 0.0));
        assert!(back.human[0].is_nan());
        assert!(decode_reward(&out[..out.len() - 1]).is_none());
        // Three joints said, two sent.
        let n = out.len();
        out[n - 4..].copy_from_slice(&3u32.to_le_bytes());
        assert!(decode_reward(&out).is_none());
    }
}
