//! Tests of the recording: encodings against their definitions, file round trips, summaries,
//! metadata, gap counting, crash leftovers and the allocation-free write path.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use acrl_shared::messages::{
    Action, EmgSample, Features, Header, HumanFeedback, JointState, MAX_ACTIVE, MAX_JOINTS, Reward,
};

use super::*;

/// Counts the allocations of the current thread, to check that `write` makes none.
struct CountingAlloc;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count_allocation() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call is forwarded to the system allocator unchanged.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_allocation();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_allocation();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_allocation();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// A file in the temporary folder, removed when dropped.
struct TempFile(PathBuf);

impl TempFile {
    fn new(name: &str) -> Self {
        let path = std::env::temp_dir().join(format!("acrl-record-{}-{name}.mcap", std::process::id()));
        let _ = std::fs::remove_file(&path);
        Self(path)
    }
    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn header(seq: u64) -> Header {
    Header::new(seq, 1_000_000_000 + seq * 1000, 1_000_000_500 + seq * 1000).with_flags((seq % 3) as u32)
}

fn header_fields(h: &Header) -> Vec<(String, Value)> {
    vec![
        ("seq".into(), Value::Uint(h.seq)),
        ("t_origin_ns".into(), Value::Uint(h.t_origin_ns)),
        ("t_pub_ns".into(), Value::Uint(h.t_pub_ns)),
        ("flags".into(), Value::Uint(u64::from(h.flags))),
    ]
}

/// The fields a payload should decode to, written out by hand for each type.
trait Expected: Recordable + acrl_shared::messages::Stamped {
    fn sample(seq: u64) -> Self;
    fn expected(&self) -> Vec<(String, Value)>;
}

fn f(name: &str, v: f64) -> (String, Value) {
    (name.into(), Value::Float(v))
}

fn u(name: &str, v: impl Into<u64>) -> (String, Value) {
    (name.into(), Value::Uint(v.into()))
}

/// The first `n` slots of `values` as the sequence `name[0]` .. `name[n-1]`.
fn seq_f(name: &str, values: &[f64], n: u32) -> Vec<(String, Value)> {
    values[..n as usize].iter().enumerate().map(|(i, v)| f(&format!("{name}[{i}]"), *v)).collect()
}

/// The joints of a sample: 1 to 3, so that the sequences' lengths vary.
fn joints_of(seq: u64) -> u32 {
    1 + (seq % 3) as u32
}

/// Values per joint for a sample: `base`, `base + step`, ... in the slots in use, 0 after.
fn per_joint(n: u32, base: f64, step: f64) -> [f64; MAX_JOINTS] {
    std::array::from_fn(|j| if j < n as usize { base + step * j as f64 } else { 0.0 })
}

impl Expected for JointState {
    fn sample(seq: u64) -> Self {
        let (k, n) = (seq as f64, joints_of(seq));
        Self {
            header: header(seq),
            theta: per_joint(n, 0.5 + k, 0.25),
            target: per_joint(n, -1.25 * k, -0.5),
            velocity: per_joint(n, 3.0, -1.0),
            misses: seq as u32 * 3,
            joints: n,
        }
    }
    fn expected(&self) -> Vec<(String, Value)> {
        let mut v = header_fields(&self.header);
        v.extend(seq_f("theta", &self.theta, self.joints));
        v.extend(seq_f("target", &self.target, self.joints));
        v.extend(seq_f("velocity", &self.velocity, self.joints));
        v.extend([u("misses", self.misses), u("joints", self.joints)]);
        v
    }
}

impl Expected for EmgSample {
    fn sample(seq: u64) -> Self {
        let mut raw = [0.0; 8];
        for (i, r) in raw.iter_mut().enumerate() {
            *r = seq as f64 * 0.1 - i as f64 * 1e-3;
        }
        let n = joints_of(seq);
        let s_emg = per_joint(n, 0.3 + seq as f64, 0.125);
        Self { header: header(seq), tick: seq / 7, raw, s_emg, closes_tick: 1, joints: n }
    }
    fn expected(&self) -> Vec<(String, Value)> {
        let mut v = header_fields(&self.header);
        v.push(u("tick", self.tick));
        v.extend(self.raw.iter().enumerate().map(|(i, r)| f(&format!("raw[{i}]"), *r)));
        v.extend(seq_f("s_emg", &self.s_emg, self.joints));
        v.extend([u("closes_tick", self.closes_tick), u("joints", self.joints)]);
        v
    }
}

impl Expected for Features {
    fn sample(seq: u64) -> Self {
        let n = joints_of(seq);
        let mut f = Self {
            header: header(seq),
            theta: per_joint(n, 1.0 / (seq as f64 + 3.0), 0.5),
            s_emg: per_joint(n, -0.5, 0.25),
            u_theta: per_joint(n, 0.25, 0.125),
            u_emg: per_joint(n, f64::MIN_POSITIVE, 0.0),
            joints: n,
            blocks: n,
            emg_age: seq as u32,
            ..Self::default()
        };
        for b in 0..n as usize {
            // Blocks of different lengths: 16, 15, 14 valid indices.
            f.n_active[b] = 16 - b as u32;
            for (i, a) in f.active[b].iter_mut().enumerate() {
                *a = (seq as u32).wrapping_mul(100).wrapping_add((b * MAX_ACTIVE + i) as u32);
            }
        }
        f
    }
    fn expected(&self) -> Vec<(String, Value)> {
        let mut v = header_fields(&self.header);
        v.extend(seq_f("theta", &self.theta, self.joints));
        v.extend(seq_f("s_emg", &self.s_emg, self.joints));
        v.extend(seq_f("u_theta", &self.u_theta, self.joints));
        v.extend(seq_f("u_emg", &self.u_emg, self.joints));
        let active: Vec<u32> = (0..self.blocks as usize).flat_map(|b| self.block(b).to_vec()).collect();
        v.extend(active.iter().enumerate().map(|(i, a)| u(&format!("active[{i}]"), *a)));
        v.extend((0..self.blocks as usize).map(|b| u(&format!("n_active[{b}]"), self.n_active[b])));
        v.extend([
            u("joints", self.joints),
            u("blocks", self.blocks),
            u("emg_age", self.emg_age),
            u("reserved", self.reserved),
        ]);
        v
    }
}

impl Expected for Reward {
    fn sample(seq: u64) -> Self {
        let n = joints_of(seq);
        Self {
            header: header(seq),
            total: per_joint(n, seq as f64 - 0.5, 1.0),
            env: per_joint(n, -1.0, 0.5),
            human: per_joint(n, 0.5, 0.0),
            presses: 2,
            source: 3,
            generation: 4,
            joints: n,
        }
    }
    fn expected(&self) -> Vec<(String, Value)> {
        let mut v = header_fields(&self.header);
        v.extend(seq_f("total", &self.total, self.joints));
        v.extend(seq_f("env", &self.env, self.joints));
        v.extend(seq_f("human", &self.human, self.joints));
        v.extend([
            u("presses", self.presses),
            u("source", self.source),
            u("generation", self.generation),
            u("joints", self.joints),
        ]);
        v
    }
}

impl Expected for Action {
    fn sample(seq: u64) -> Self {
        let n = joints_of(seq);
        Self {
            header: header(seq),
            a: per_joint(n, 0.01 * seq as f64, 0.001),
            mu: per_joint(n, -0.02, 0.01),
            sigma: per_joint(n, 1.5, -0.5),
            delta: per_joint(1, -(seq as f64), 0.0),
            update: Action::UPDATED,
            hold: 0,
            reward_source: 3,
            reward_generation: seq as u32,
            h: per_joint(n, 0.25 - 0.001 * seq as f64, 0.1),
            h_known: per_joint(n, 2.5, 1.0),
            joints: n,
            critics: 1,
        }
    }
    fn expected(&self) -> Vec<(String, Value)> {
        let mut v = header_fields(&self.header);
        v.extend(seq_f("a", &self.a, self.joints));
        v.extend(seq_f("mu", &self.mu, self.joints));
        v.extend(seq_f("sigma", &self.sigma, self.joints));
        v.extend(seq_f("delta", &self.delta, self.critics));
        v.extend(seq_f("h", &self.h, self.joints));
        v.extend(seq_f("h_known", &self.h_known, self.joints));
        v.extend([
            u("update", self.update),
            u("hold", self.hold),
            u("reward_source", self.reward_source),
            u("reward_generation", self.reward_generation),
            u("joints", self.joints),
            u("critics", self.critics),
        ]);
        v
    }
}

impl Expected for HumanFeedback {
    fn sample(seq: u64) -> Self {
        Self {
            header: header(seq),
            due_tick: HumanFeedback::NEXT_TICK,
            value: if seq.is_multiple_of(2) { 1.0 } else { -1.0 },
            kind: HumanFeedback::PRESS,
            source: HumanFeedback::KEYBOARD,
            generation: 2,
            joint: if seq.is_multiple_of(2) { acrl_shared::messages::ALL_JOINTS } else { 1 },
        }
    }
    fn expected(&self) -> Vec<(String, Value)> {
        let mut v = header_fields(&self.header);
        v.extend([
            u("due_tick", self.due_tick),
            f("value", self.value),
            u("kind", self.kind),
            u("source", self.source),
            u("generation", self.generation),
            u("joint", self.joint),
        ]);
        v
    }
}

/// Encodes a sample and decodes it by its definition: the names, order and values must match.
fn check_encoding<T: Expected>() {
    let definition = MessageDefinition::parse(T::ROS2MSG).unwrap();
    for seq in [0, 1, 7, 123_456_789] {
        let sample = T::sample(seq);
        let mut out = vec![0xAA; 3]; // appends after what is there
        sample.encode_cdr(&mut out);
        assert_eq!(&out[..3], &[0xAA; 3]);
        let cdr = &out[3..];
        assert_eq!(&cdr[..4], &[0, 1, 0, 0], "{}: encapsulation header", T::SCHEMA_NAME);
        // Only the joints in use are encoded: never more than the struct's bytes (and the
        // sequences' lengths).
        assert!(cdr.len() <= 4 + size_of::<T>() + 4 * 12, "{}: encoded length {}", T::SCHEMA_NAME, cdr.len());
        let expected = sample.expected();
        let names: Vec<String> = expected.iter().map(|(n, _)| n.clone()).collect();
        let decoded = definition.decode(cdr).unwrap();
        assert_eq!(definition.field_names(&decoded.lens), names, "{}: field names", T::SCHEMA_NAME);
        let wanted: Vec<Value> = expected.into_iter().map(|(_, v)| v).collect();
        assert_eq!(decoded.values, wanted, "{}: values of seq {seq}", T::SCHEMA_NAME);
        for (k, name) in names.iter().enumerate() {
            assert_eq!(definition.position(name, &decoded.lens), Some(k), "{}: {name}", T::SCHEMA_NAME);
        }
        assert_eq!(Recordable::header(&sample).seq, seq);
    }
}

#[test]
fn every_payload_encodes_as_its_definition_says() {
    check_encoding::<JointState>();
    check_encoding::<EmgSample>();
    check_encoding::<Features>();
    check_encoding::<Reward>();
    check_encoding::<Action>();
    check_encoding::<HumanFeedback>();
}

#[test]
fn definitions_are_flat_ros2msg() {
    assert_eq!(JointState::SCHEMA_NAME, "acrl_msgs/msg/JointState");
    assert_eq!(
        JointState::ROS2MSG,
        "uint64 seq\nuint64 t_origin_ns\nuint64 t_pub_ns\nuint32 flags\nfloat64[] theta\nfloat64[] target\nfloat64[] velocity\nuint32 misses\nuint32 joints\n"
    );
    assert!(EmgSample::ROS2MSG.contains("\nfloat64[8] raw\nfloat64[] s_emg\n"));
    assert!(Features::ROS2MSG.contains("\nuint32[] active\nuint32[] n_active\n"));
    let names = [
        JointState::SCHEMA_NAME,
        EmgSample::SCHEMA_NAME,
        Features::SCHEMA_NAME,
        Reward::SCHEMA_NAME,
        Action::SCHEMA_NAME,
        HumanFeedback::SCHEMA_NAME,
    ];
    for name in names {
        assert!(name.starts_with("acrl_msgs/msg/"), "{name}");
    }
}

#[test]
fn encoding_is_aligned_relative_to_the_header() {
    // JointState of two joints: three eight-byte header fields, the four-byte flags, the
    // sequence's four-byte length, its two eight-byte values, ..., then two four-byte fields.
    let s = JointState::sample(10);
    assert_eq!(s.joints, 2);
    let mut out = Vec::new();
    s.encode_cdr(&mut out);
    assert_eq!(&out[4..12], &10u64.to_le_bytes());
    assert_eq!(&out[28..32], &1u32.to_le_bytes(), "flags = seq % 3");
    assert_eq!(&out[32..36], &2u32.to_le_bytes(), "theta's length: no padding before it");
    assert_eq!(&out[36..44], &s.theta[0].to_le_bytes());
    assert_eq!(&out[52..56], &2u32.to_le_bytes(), "target's length");
    assert_eq!(&out[56..60], &[0; 4], "padding to eight");
    assert_eq!(&out[60..68], &s.target[0].to_le_bytes());
    // A string pads what follows to its own alignment.
    let mut gap = Vec::new();
    schema::encode_gap(&mut gap, "abc", 5, 6, 2, 2);
    assert_eq!(&gap[4..8], &4u32.to_le_bytes()); // "abc" + NUL
    assert_eq!(&gap[8..12], b"abc\0");
    assert_eq!(&gap[12..20], &5u64.to_le_bytes()); // offset 8 of the body: already aligned
    let mut gap = Vec::new();
    schema::encode_gap(&mut gap, "ab", 5, 6, 2, 2);
    assert_eq!(&gap[8..11], b"ab\0");
    assert_eq!(gap[11], 0); // padding to 8
    assert_eq!(&gap[12..20], &5u64.to_le_bytes());
    let values = MessageDefinition::parse(schema::GAP_ROS2MSG).unwrap().decode(&gap).unwrap().values;
    assert_eq!(values[0], Value::Text("ab".into()));
    assert_eq!(values[4], Value::Uint(2));
}

#[test]
fn definition_parser_skips_comments_and_constants_and_refuses_what_it_cannot_decode() {
    let d =
        MessageDefinition::parse("# a comment\nuint32 END=1\nint16 x # trailing\n\nbool[2] b\nstring s\n")
            .unwrap();
    assert_eq!(d.field_names(&[]), ["x", "b[0]", "b[1]", "s"]);
    let mut data = vec![0, 1, 0, 0];
    data.extend_from_slice(&(-3i16).to_le_bytes());
    data.extend_from_slice(&[1, 0]);
    data.extend_from_slice(&2u32.to_le_bytes());
    data.extend_from_slice(b"z\0");
    let values = d.decode(&data).unwrap().values;
    assert_eq!(values, [Value::Int(-3), Value::Bool(true), Value::Bool(false), Value::Text("z".into())]);
    let e = d.decode(&data[..7]).unwrap_err();
    assert_eq!(e, DecodeError::Short { field: "b[1]".into(), body: 3 });
    assert!(e.to_string().contains("ends inside field `b[1]`"), "{e}");
    let mut big_endian = data.clone();
    big_endian[1] = 0;
    assert!(matches!(d.decode(&big_endian), Err(DecodeError::NotLittleEndian(_))));
    let mut long = data.clone();
    long.extend_from_slice(&[1, 2]);
    assert!(d.decode(&long).unwrap_err().to_string().contains("after its last field"));
    assert!(MessageDefinition::parse("float64[<=4] x").is_err(), "bounded sequences");
    assert!(MessageDefinition::parse("string[] x").is_err());
    // A sequence: its length, then its values; the lengths say where each value is.
    let d = MessageDefinition::parse("float64[] x\nuint8 y\n").unwrap();
    let mut data = vec![0, 1, 0, 0];
    data.extend_from_slice(&2u32.to_le_bytes());
    data.extend_from_slice(&[0; 4]);
    data.extend_from_slice(&1.5f64.to_le_bytes());
    data.extend_from_slice(&(-2.0f64).to_le_bytes());
    data.push(7);
    let decoded = d.decode(&data).unwrap();
    assert_eq!(decoded.lens, [2]);
    assert_eq!(decoded.values, [Value::Float(1.5), Value::Float(-2.0), Value::Uint(7)]);
    assert_eq!(d.field_names(&decoded.lens), ["x[0]", "x[1]", "y"]);
    assert_eq!((d.position("x[1]", &decoded.lens), d.position("y", &decoded.lens)), (Some(1), Some(2)));
    assert_eq!(d.position("x[2]", &decoded.lens), None, "past the message's length");
    data[4] = 200;
    assert!(matches!(d.decode(&data), Err(DecodeError::Short { .. })), "a length past the message");
    let e = MessageDefinition::parse("geometry_msgs/Point p").unwrap_err();
    assert!(matches!(e, DefinitionError::Line { line: 1, .. }), "{e}");
    assert!(e.to_string().contains("line 1: `geometry_msgs/Point p`"), "{e}");
    assert_eq!(MessageDefinition::parse("# nothing\n"), Err(DefinitionError::NoFields));
}

fn config_and_run() -> (String, BTreeMap<String, String>) {
    let toml = "[run]\nreward = \"fixed\"\nseed = 3\n".to_string();
    let run =
        BTreeMap::from([("mode".to_string(), "realtime".to_string()), ("seed".to_string(), "3".to_string())]);
    (toml, run)
}

/// Writes `n` samples of `T` with seqs 0..n on `topic`.
fn write_all<T: Expected>(rec: &mut Recording, topic: &str, n: u64) -> TopicId {
    let id = rec.add_topic::<T>(topic).unwrap();
    for seq in 0..n {
        rec.write(id, &T::sample(seq), 5_000_000_000 + seq * 1000).unwrap();
    }
    id
}

/// Checks that the messages on `topic` decode to the samples written by [`write_all`].
fn check_topic<T: Expected>(data: &TopicData, n: u64) {
    assert_eq!(data.schema_name, T::SCHEMA_NAME);
    assert_eq!(data.messages.len() as u64, n, "/{}", data.topic);
    assert!(data.complete);
    for (i, m) in data.messages.iter().enumerate() {
        let sample = T::sample(i as u64);
        assert_eq!(m.log_time, 5_000_000_000 + i as u64 * 1000);
        assert_eq!(m.publish_time, Recordable::header(&sample).t_pub_ns);
        assert_eq!(m.sequence, i as u32);
        let wanted: Vec<Value> = sample.expected().into_iter().map(|(_, v)| v).collect();
        assert_eq!(m.values, wanted, "/{} message {i}", data.topic);
    }
}

#[test]
fn every_payload_round_trips_through_a_file() {
    let file = TempFile::new("round-trip");
    let (toml, run) = config_and_run();
    let mut rec = Recording::create(file.path(), &toml, &run).unwrap();
    write_all::<JointState>(&mut rec, "joint_state", 50);
    write_all::<EmgSample>(&mut rec, "emg", 300);
    write_all::<Features>(&mut rec, "features", 50);
    write_all::<Reward>(&mut rec, "reward", 49);
    write_all::<Action>(&mut rec, "/action", 48); // a leading slash is tolerated
    write_all::<HumanFeedback>(&mut rec, "feedback", 5);
    // A second topic of the same type shares the schema.
    write_all::<JointState>(&mut rec, "joint_state_copy", 3);
    rec.flush().unwrap();
    let summary = rec.finish().unwrap();
    assert_eq!(summary.dropped, 0);
    assert_eq!(summary.path, file.path().display().to_string());
    let counts = [
        ("action", 48),
        ("emg", 300),
        ("feedback", 5),
        ("features", 50),
        ("joint_state", 50),
        ("joint_state_copy", 3),
        ("reward", 49),
    ];
    let counts: BTreeMap<String, u64> = counts.iter().map(|(t, n)| (t.to_string(), *n)).collect();
    assert_eq!(summary.messages, counts);

    let topics = ["joint_state", "emg", "features", "reward", "action", "feedback", "joint_state_copy"];
    let all = read_topics(file.path(), &topics).unwrap();
    check_topic::<JointState>(&all["joint_state"], 50);
    check_topic::<EmgSample>(&all["emg"], 300);
    check_topic::<Features>(&all["features"], 50);
    check_topic::<Reward>(&all["reward"], 49);
    check_topic::<Action>(&all["action"], 48);
    check_topic::<HumanFeedback>(&all["feedback"], 5);
    check_topic::<JointState>(&all["joint_state_copy"], 3);

    // The column and row helpers a report uses.
    let js = read_topic(file.path(), "/joint_state").unwrap();
    let theta = js.column("theta[0]").unwrap();
    assert_eq!(theta.len(), 50);
    assert_eq!(theta[3], 3.5);
    assert_eq!(js.column_u64("t_origin_ns").unwrap()[2], header(2).t_origin_ns);
    assert_eq!(js.column_u64("theta[0]"), None);
    assert_eq!(js.column("nope"), None);
    assert_eq!(js.column("theta[2]"), None, "not every message has a third joint");
    assert_eq!(js.value(5, "theta[2]"), Some(&Value::Float(JointState::sample(5).theta[2])));
    let row = js.row(4).unwrap();
    assert_eq!(row["seq"], 4.0);
    assert_eq!(row["target[0]"], -5.0);
    assert_eq!(row["target[1]"], -5.5);
    assert_eq!(js.value(4, "misses"), Some(&Value::Uint(12)));
    assert_eq!(all["emg"].column("raw[7]").unwrap()[10], EmgSample::sample(10).raw[7]);
    let e = read_topic(file.path(), "nope").unwrap_err();
    assert!(matches!(&e, RecordError::NoTopic { topic, .. } if topic == "nope"), "{e}");
    assert!(e.to_string().ends_with("no topic /nope"), "{e}");

    // The summary section agrees, and names one schema per payload type.
    let back = read_summary(file.path()).unwrap();
    assert_eq!(back.messages, counts);
    assert_eq!(back.schemas["joint_state_copy"], "acrl_msgs/msg/JointState");
    assert_eq!(back.schemas["emg"], "acrl_msgs/msg/EmgSample");
    assert!(back.chunks >= 1);
    assert_eq!(back.start_ns, 5_000_000_000);
    assert_eq!(back.end_ns, 5_000_000_000 + 299 * 1000);
    let summary = mcap::Summary::read(&std::fs::read(file.path()).unwrap()).unwrap().unwrap();
    assert_eq!(summary.schemas.len(), 6);
    assert_eq!(summary.channels.len(), 7);
}

#[test]
fn metadata_holds_the_configuration_the_run_and_the_counts() {
    let file = TempFile::new("metadata");
    let (toml, run) = config_and_run();
    let mut rec = Recording::create(file.path(), &toml, &run).unwrap();
    write_all::<Reward>(&mut rec, "reward", 4);
    rec.finish().unwrap();
    let back = read_summary(file.path()).unwrap();
    assert_eq!(back.metadata_names(), ["config", "recording", "run"]);
    assert_eq!(back.metadata["config"]["toml"], toml);
    assert_eq!(back.metadata["run"], run);
    assert_eq!(back.metadata["recording"]["reward.messages"], "4");
    assert_eq!(back.metadata["recording"]["messages"], "4");
    assert_eq!(back.dropped(), Some(0));
}

#[test]
fn the_whole_file_streams_with_the_strict_reader() {
    let file = TempFile::new("stream");
    let (toml, run) = config_and_run();
    let mut rec = Recording::create(file.path(), &toml, &run).unwrap();
    let id = rec.add_topic::<EmgSample>("emg").unwrap();
    // Enough data for several 1 MiB chunks, with flushes cutting chunks short too.
    for seq in 0..25_000u64 {
        rec.write(id, &EmgSample::sample(seq), seq).unwrap();
        if seq.is_multiple_of(7_000) {
            rec.flush().unwrap();
        }
    }
    let js = write_all::<JointState>(&mut rec, "joint_state", 10);
    rec.note_gap(js, 20, 29, 99).unwrap();
    rec.finish().unwrap();
    let buf = std::fs::read(file.path()).unwrap();
    let mut per_topic: BTreeMap<String, u64> = BTreeMap::new();
    for message in mcap::MessageStream::new(&buf).unwrap() {
        let message = message.unwrap();
        let schema = message.channel.schema.as_ref().unwrap();
        assert_eq!(message.channel.message_encoding, "cdr");
        assert_eq!(schema.encoding, "ros2msg");
        MessageDefinition::parse(std::str::from_utf8(&schema.data).unwrap())
            .unwrap()
            .decode(&message.data)
            .unwrap();
        *per_topic.entry(message.channel.topic.clone()).or_default() += 1;
    }
    let wanted = BTreeMap::from([
        ("/emg".to_string(), 25_000),
        ("/joint_state".to_string(), 10),
        ("/recording_gaps".to_string(), 1),
    ]);
    assert_eq!(per_topic, wanted);
    let back = read_summary(file.path()).unwrap();
    assert!(back.chunks >= 4, "{} chunks", back.chunks);
    assert_eq!(back.messages["emg"], 25_000);
    assert_eq!(back.messages["recording_gaps"], 1);
}

#[test]
fn sequence_gaps_are_counted_per_topic() {
    let file = TempFile::new("gaps");
    let (toml, run) = config_and_run();
    let mut rec = Recording::create(file.path(), &toml, &run).unwrap();
    let a = rec.add_topic::<JointState>("a").unwrap();
    let b = rec.add_topic::<JointState>("b").unwrap();
    let c = rec.add_topic::<Action>("c").unwrap();
    // The first sample starts the count wherever it is; 3 and 4 are missing, then 9.
    for seq in [10, 11, 12, 15, 16, 18] {
        rec.write(a, &JointState::sample(seq), seq).unwrap();
    }
    assert_eq!(rec.topic_counts(a), Some((6, 3)));
    // Told to expect 0, a first sample of 4 means 4 were missed; a restart costs nothing.
    rec.expect_seq(b, 0).unwrap();
    for seq in [4, 5, 0, 1, 3] {
        rec.write(b, &JointState::sample(seq), seq).unwrap();
    }
    assert_eq!(rec.topic_counts(b), Some((5, 5)));
    assert_eq!(rec.summary().dropped, 8);
    // A gap noted explicitly counts once, even when the next sample arrives after it.
    rec.write(c, &Action::sample(0), 0).unwrap();
    rec.note_gap(c, 1, 100, 7_000).unwrap();
    rec.write(c, &Action::sample(101), 8_000).unwrap();
    assert_eq!(rec.topic_counts(c), Some((2, 100)));
    // A noted gap before any sample sets the expectation.
    let d = rec.add_topic::<Action>("d").unwrap();
    rec.note_gap(d, 0, 1, 9_000).unwrap();
    rec.write(d, &Action::sample(3), 9_500).unwrap();
    assert_eq!(rec.topic_counts(d), Some((1, 3)));
    assert!(rec.note_gap(d, 5, 4, 0).is_err());
    let summary = rec.summary();
    assert_eq!(summary.dropped, 8 + 100 + 3);
    // Every gap is a message of its own, the ones seen in the sequence numbers too.
    assert_eq!(summary.messages["recording_gaps"], 7);
    assert_eq!(summary.messages["c"], 2);
    let finished = rec.finish().unwrap();
    assert_eq!(finished, summary);

    let back = read_summary(file.path()).unwrap();
    assert_eq!(back.dropped(), Some(111));
    assert_eq!(back.metadata["recording"]["a.dropped"], "3");
    assert_eq!(back.metadata["recording"]["c.dropped"], "100");
    assert_eq!(back.messages, finished.messages);
    let gaps = read_topic(file.path(), GAPS_TOPIC).unwrap();
    assert_eq!(gaps.schema_name, "acrl_msgs/msg/RecordingGap");
    assert_eq!(gaps.messages.len(), 7);
    let topics: Vec<&str> = (0..7).map(|i| gaps.value(i, "topic").and_then(Value::as_str).unwrap()).collect();
    assert_eq!(topics, ["a", "a", "b", "b", "c", "d", "d"]);
    assert_eq!(gaps.column_u64("first_missing").unwrap(), [13, 17, 0, 2, 1, 0, 2]);
    assert_eq!(gaps.column_u64("last_missing").unwrap(), [14, 17, 3, 2, 100, 1, 2]);
    assert_eq!(gaps.column_u64("missing").unwrap(), [2, 1, 4, 1, 100, 2, 1]);
    assert_eq!(gaps.column_u64("dropped_total").unwrap(), [2, 3, 7, 8, 108, 110, 111]);
    assert_eq!(gaps.messages[5].log_time, 9_000);
    assert_eq!(gaps.column("topic"), None);
    assert_eq!(gaps.row(0).unwrap().len(), 4);
}

#[test]
fn a_killed_recorder_leaves_what_it_flushed_readable() {
    let file = TempFile::new("killed");
    let copy = TempFile::new("killed-copy");
    let (toml, run) = config_and_run();
    let mut rec = Recording::create(file.path(), &toml, &run).unwrap();
    let id = rec.add_topic::<Features>("features").unwrap();
    for seq in 0..500 {
        rec.write(id, &Features::sample(seq), seq).unwrap();
    }
    rec.flush().unwrap();
    // Written but not flushed: more than the file buffer holds, so part reaches the file.
    for seq in 500..2_000 {
        rec.write(id, &Features::sample(seq), seq).unwrap();
    }
    // What a kill -9 now leaves on disk.
    std::fs::copy(file.path(), copy.path()).unwrap();
    let len = std::fs::metadata(copy.path()).unwrap().len();
    assert!(len > 500 * 100, "{len} bytes");
    let e = read_summary(copy.path()).unwrap_err();
    // Its end is cut off mid-chunk: the summary section's place holds no magic number.
    assert!(matches!(&e, RecordError::Unfinished { path } if path == copy.path()), "{e}");
    assert!(e.to_string().contains(&copy.path().display().to_string()), "{e}");
    let data = read_topic(copy.path(), "features").unwrap();
    assert!(!data.complete);
    assert_eq!(data.messages.len(), 500);
    check_prefix(&data);
    // Finished as the next recorder finishes it: the complete chunk kept, the open one not.
    let finished = crate::segment::finish(copy.path()).unwrap();
    let crate::segment::Finished::Recovered(recovery) = finished else { panic!("{finished:?}") };
    assert_eq!((recovery.chunks, recovery.messages), (1, 500));
    assert!(recovery.lost_bytes > 0 && recovery.stopped.is_some(), "{recovery:?}");
    let data = read_topic(copy.path(), "features").unwrap();
    assert!(data.complete);
    assert_eq!(data.messages.len(), 500);
    check_prefix(&data);
    let segment = crate::segment::read_segment(copy.path()).unwrap();
    assert!(!segment.complete, "a recovered segment lost its open chunk");
    // The samples' flags are `seq % 3`: 499 is an end mark, 498 the newest data sample.
    let facts = segment.facts.topics["features"];
    assert_eq!(
        (facts.messages, facts.first, facts.last, facts.end_seq),
        (500, Some((0, 0)), Some((0, 498)), Some(499))
    );
    assert_eq!(read_summary(copy.path()).unwrap().metadata["run"], run, "its metadata kept");
    assert_eq!(crate::segment::finish(copy.path()).unwrap(), crate::segment::Finished::Whole);
    // A writer killed before its first write leaves a file without a header: it goes.
    std::fs::write(copy.path(), &std::fs::read(copy.path()).unwrap()[..5]).unwrap();
    assert_eq!(crate::segment::finish(copy.path()).unwrap(), crate::segment::Finished::Empty);
    assert!(!copy.path().exists());
    // The original still finishes normally.
    let summary = rec.finish().unwrap();
    assert_eq!(summary.messages["features"], 2_000);
    let data = read_topic(file.path(), "features").unwrap();
    assert!(data.complete);
    assert_eq!(data.messages.len(), 2_000);
}

fn check_prefix(data: &TopicData) {
    for (i, m) in data.messages.iter().enumerate() {
        assert_eq!(m.sequence, i as u32);
        assert_eq!(data.value(i, "emg_age"), Some(&Value::Uint(i as u64)));
    }
}

#[test]
fn a_dropped_recording_is_still_finished() {
    let file = TempFile::new("dropped");
    let (toml, run) = config_and_run();
    let mut rec = Recording::create(file.path(), &toml, &run).unwrap();
    write_all::<Action>(&mut rec, "action", 10);
    drop(rec);
    let back = read_summary(file.path()).unwrap();
    assert_eq!(back.messages["action"], 10);
    assert_eq!(back.dropped(), None);
}

#[test]
fn writing_a_sample_allocates_nothing() {
    let file = TempFile::new("alloc");
    let (toml, run) = config_and_run();
    let mut rec = Recording::create(file.path(), &toml, &run).unwrap();
    let js = rec.add_topic::<JointState>("joint_state").unwrap();
    let ft = rec.add_topic::<Features>("features").unwrap();
    let emg = rec.add_topic::<EmgSample>("emg").unwrap();
    let mut seq = 0;
    let mut write_some = |rec: &mut Recording, n: u64| {
        for _ in 0..n {
            rec.write(js, &JointState::sample(seq), seq).unwrap();
            rec.write(ft, &Features::sample(seq), seq).unwrap();
            rec.write(emg, &EmgSample::sample(seq), seq).unwrap();
            seq += 1;
        }
    };
    write_some(&mut rec, 100);
    let before = allocations();
    write_some(&mut rec, 1_000);
    let made = allocations() - before;
    // 3000 writes; only the mcap writer's per-chunk message indexes grow (by doubling).
    assert!(made <= 24, "{made} allocations in 3000 writes");
    rec.finish().unwrap();
}

#[test]
fn errors_name_the_file_and_the_problem() {
    let missing = Path::new("/nonexistent-acrl-dir/run.mcap");
    let (toml, run) = config_and_run();
    let e = Recording::create(missing, &toml, &run).err().unwrap().to_string();
    assert!(e.starts_with("/nonexistent-acrl-dir/run.mcap: cannot create the recording: "), "{e}");
    let e = read_summary(missing).unwrap_err().to_string();
    assert!(e.starts_with("/nonexistent-acrl-dir/run.mcap: cannot read the recording: "), "{e}");

    let file = TempFile::new("errors");
    let mut rec = Recording::create(file.path(), &toml, &run).unwrap();
    let a = rec.add_topic::<JointState>("a").unwrap();
    assert_eq!(rec.add_topic::<JointState>("a").unwrap(), a);
    let e = rec.add_topic::<Action>("a").unwrap_err().to_string();
    assert!(e.contains("/a already carries acrl_msgs/msg/JointState"), "{e}");
    assert!(rec.add_topic::<Action>(GAPS_TOPIC).is_err());
    assert!(rec.add_topic::<Action>("").is_err());
    let e = rec.write(a, &Action::sample(0), 0).unwrap_err().to_string();
    assert!(e.contains("cannot write to /a"), "{e}");
    let mut other = Recording::create(&file.path().with_extension("other"), &toml, &run).unwrap();
    let b = other.add_topic::<Action>("b").unwrap();
    let c = other.add_topic::<Action>("c").unwrap();
    let e = rec.write(c, &Action::sample(0), 0).unwrap_err();
    assert!(matches!(e, RecordError::UnknownTopic { id: 1, .. }), "{e}");
    let _ = b;
    drop(other);
    let _ = std::fs::remove_file(file.path().with_extension("other"));
    rec.finish().unwrap();
}

#[test]
fn a_recording_goes_on_in_a_new_file_with_the_same_topics_and_its_gap_count() {
    let first = TempFile::new("roll-1");
    let second = TempFile::new("roll-2");
    let (toml, run) = config_and_run();
    let mut rec = Recording::create(first.path(), &toml, &run).unwrap();
    let js = rec.add_topic::<JointState>("joint_state").unwrap();
    let ft = rec.add_topic::<Features>("features").unwrap();
    for seq in 0..300 {
        rec.write(js, &JointState::sample(seq), seq).unwrap();
        rec.write(ft, &Features::sample(seq), seq).unwrap();
    }
    rec.flush().unwrap();
    assert_eq!(rec.chunks(), 1);
    let done = rec.roll(second.path()).unwrap();
    assert_eq!((done.messages["joint_state"], done.dropped), (300, 0));
    assert_eq!(rec.chunks(), 0, "the new file's count starts afresh");
    // The sequence goes on across the files: a gap at the change is the new file's.
    for seq in 310..400 {
        rec.write(js, &JointState::sample(seq), seq).unwrap();
    }
    let summary = rec.finish().unwrap();
    assert_eq!((summary.messages["joint_state"], summary.messages["features"], summary.dropped), (90, 0, 10));
    for (file, messages) in [(first.path(), 600), (second.path(), 90 + 1)] {
        let back = read_summary(file).unwrap();
        assert_eq!(back.messages.values().sum::<u64>(), messages, "{}", file.display());
        assert_eq!(back.metadata["run"], run, "every file has the run's metadata");
        assert_eq!(back.schemas["joint_state"], "acrl_msgs/msg/JointState");
    }
    let facts = crate::segment::read_segment(second.path()).unwrap().facts;
    let js_facts = facts.topics["joint_state"];
    // Flags are `seq % 3`: 310 is an end mark and 311 a warm-up sample; 312 and 399 are data.
    assert_eq!(
        (js_facts.messages, js_facts.dropped, js_facts.first, js_facts.last),
        (90, 10, Some((0, 312)), Some((0, 399)))
    );
}
