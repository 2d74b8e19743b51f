//! An arm that ROS 2 drives, as a ros2_control arm is reached through rmw_zenoh: the goals
//! of every joint, in the controller's joint order, as one `std_msgs/msg/Float64MultiArray` on
//! `CONTROLLER/commands` (a forward position controller), and the angles from
//! `sensor_msgs/msg/JointState` on `/joint_states`, taken by the joints' names.
//!
//! Zenoh hands each joint state to a callback on its own thread, which keeps only the newest
//! angle of each joint and when it came; the arm's tick reads that and never waits for the
//! network. An angle older than the state timeout is no angle (the link is lost): the tick
//! holds, and the arm goes on when joint states come again. Sending never waits either
//! (congestion control `drop`). Samples of another type or type hash, malformed ones and
//! duplicates are dropped and counted, as the bridge's inbound topics are.

use crate::inbound::{Seen, TopicCounts, attachment_of, type_of_key};
use crate::role::{BridgeError, peer_config};
use crate::ros2::{self, FLOAT64_MULTI_ARRAY, JOINT_STATE, MessageType, NodeTokenParts};
use acrl_node::device_report::Ros2ArmReport;
use acrl_shared::devices::Ros2ArmParams;
use acrl_shared::ros2::cdr::{CdrReader, CdrWriter};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};

/// The Zenoh session of the devices on ROS 2 (`[devices.ros2]`): the arm's, the remote EMG's.
pub fn device_session(p: &Ros2ArmParams) -> Result<zenoh::Session, BridgeError> {
    let c = peer_config("devices.ros2.zenoh_config", &p.listen, &p.connect, p.zenoh_config.as_deref())?;
    zenoh::open(c).wait().map_err(|e| BridgeError::Open(e.to_string()))
}

/// The ROS 2 node the arm announces.
pub const NODE_NAME: &str = "acrl_arm";
/// The topic the angles come on.
pub const JOINT_STATES: &str = "/joint_states";

/// What the callback keeps of the joint states: each joint's newest angle and when it came.
#[derive(Debug, Default)]
struct Sensed {
    theta: Vec<Option<(f64, Instant)>>,
    counts: TopicCounts,
    seen: Seen,
    /// The first refusal of another type, named once in the log.
    foreign_said: bool,
}

/// Why the arm could not be reached or used.
#[derive(Debug, thiserror::Error)]
pub enum Ros2ArmError {
    #[error(transparent)]
    Zenoh(#[from] BridgeError),
    /// No joint state with every joint came in time.
    #[error(
        "no {JOINT_STATES} with joint{} {} came within {waited:?} on {endpoints}: is the controller's \
         joint_state_broadcaster running, and the names those of its joints?",
        if missing.len() == 1 { "" } else { "s" },
        missing.join(", ")
    )]
    NoJointStates { missing: Vec<String>, waited: Duration, endpoints: String },
    /// The newest angle of a joint is too old: the link is lost or the controller stopped.
    #[error("no {JOINT_STATES} of joint {joint} for {age_ms} ms")]
    Stale { joint: String, age_ms: u64 },
    /// The goals could not be handed to Zenoh (the session is closed).
    #[error("cannot send the goals on {key}: {detail}")]
    Send { key: String, detail: String },
}

/// The arm's Zenoh session: the publisher of the goals and the subscription to the angles.
pub struct Ros2Arm {
    session: zenoh::Session,
    commands: Publisher<'static>,
    _subscriber: Subscriber<()>,
    _tokens: Vec<LivelinessToken>,
    sensed: Arc<Mutex<Sensed>>,
    names: Vec<String>,
    controller: String,
    commands_key: String,
    joint_states_key: String,
    gid: [u8; 16],
    sent: u64,
    state_timeout: Duration,
    buf: Vec<u8>,
}

fn lock(s: &Mutex<Sensed>) -> MutexGuard<'_, Sensed> {
    s.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Ros2Arm {
    /// Opens the session of `p`, announces the node, its publisher of the goals and its
    /// subscription to the angles, and waits until every joint of `names` has an angle.
    ///
    /// Call it from a thread of the kernel's ordinary scheduling: Zenoh's threads, started
    /// here, inherit the caller's.
    pub fn open(controller: &str, names: &[String], p: &Ros2ArmParams) -> Result<Self, Ros2ArmError> {
        let z = device_session(p)?;
        let zid = z.zid();
        let commands_topic = format!("{controller}/commands");
        let commands_key = ros2::topic_keyexpr(p.domain_id, &commands_topic, &FLOAT64_MULTI_ARRAY);
        let joint_states_key = ros2::topic_keyexpr(p.domain_id, JOINT_STATES, &JOINT_STATE);
        let commands = ros2::lossy_publisher(&z, &commands_key)?;
        let sensed = Arc::new(Mutex::new(Sensed { theta: vec![None; names.len()], ..Sensed::default() }));
        let (into, wanted) = (Arc::clone(&sensed), names.to_vec());
        let subscriber =
            ros2::subscribe_every_type(&z, p.domain_id, JOINT_STATES, move |key, payload, at| {
                take(&mut lock(&into), &wanted, key, payload, at);
            })?;
        let node = NodeTokenParts::of_session(p.domain_id, &z, NODE_NAME);
        let tokens = ros2::announce(
            &z,
            [
                node.node_token(),
                node.publisher_token(1, &commands_topic, &FLOAT64_MULTI_ARRAY),
                node.subscriber_token(2, JOINT_STATES, &JOINT_STATE),
            ],
        )?;
        let arm = Self {
            session: z,
            commands,
            _subscriber: subscriber,
            _tokens: tokens,
            sensed,
            names: names.to_vec(),
            controller: controller.to_string(),
            commands_key,
            joint_states_key,
            gid: ros2::gid_of(zid.to_le_bytes(), 1),
            sent: 0,
            state_timeout: Duration::from_secs_f64(p.state_timeout_ms / 1e3),
            buf: Vec::with_capacity(256),
        };
        let waited = Duration::from_secs_f64(p.connect_timeout_s);
        let until = Instant::now() + waited;
        loop {
            let missing = arm.missing();
            if missing.is_empty() {
                return Ok(arm);
            }
            if Instant::now() >= until {
                let endpoints = match &p.zenoh_config {
                    Some(file) => file.display().to_string(),
                    None => p.connect.iter().chain(&p.listen).cloned().collect::<Vec<_>>().join(", "),
                };
                arm.close();
                return Err(Ros2ArmError::NoJointStates { missing, waited, endpoints });
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// The joints that have had no angle yet.
    fn missing(&self) -> Vec<String> {
        let s = lock(&self.sensed);
        self.names.iter().zip(&s.theta).filter(|(_, t)| t.is_none()).map(|(n, _)| n.clone()).collect()
    }

    /// Each joint's newest angle, into `theta`, unless one is older than the state timeout.
    pub fn sense(&self, theta: &mut [f64]) -> Result<(), Ros2ArmError> {
        let s = lock(&self.sensed);
        let now = Instant::now();
        for ((out, newest), name) in theta.iter_mut().zip(&s.theta).zip(&self.names) {
            let Some((angle, at)) = *newest else {
                return Err(Ros2ArmError::Stale { joint: name.clone(), age_ms: u64::MAX });
            };
            let age = now.saturating_duration_since(at);
            if age > self.state_timeout {
                return Err(Ros2ArmError::Stale { joint: name.clone(), age_ms: age.as_millis() as u64 });
            }
            *out = angle;
        }
        Ok(())
    }

    /// Sends `goals` (one a joint, rad) to the controller, without waiting for the network.
    pub fn command(&mut self, goals: &[f64]) -> Result<(), Ros2ArmError> {
        self.buf.clear();
        encode_float64_multi_array(&mut self.buf, goals);
        self.commands
            .put(self.buf.as_slice())
            .attachment(ros2::attachment(self.sent as i64 + 1, ros2::source_time_ns(), &self.gid))
            .wait()
            .map_err(|e| Ros2ArmError::Send { key: self.commands_key.clone(), detail: e.to_string() })?;
        self.sent += 1;
        Ok(())
    }

    /// What became of the goals and the joint states so far (the ticks held are the
    /// caller's to count).
    pub fn report(&self) -> Ros2ArmReport {
        let c = lock(&self.sensed).counts;
        Ros2ArmReport {
            controller: self.controller.clone(),
            commands_key: self.commands_key.clone(),
            joint_states_key: self.joint_states_key.clone(),
            commands: self.sent,
            joint_states: c.taken,
            refused: c.refused,
            malformed: c.malformed,
            duplicate: c.duplicate,
            without_joints: c.not_taken,
            errors: 0,
        }
    }

    /// Leaves the ROS 2 graph and closes the session. A forward position controller holds the
    /// last goal; nothing more is sent.
    pub fn close(self) {
        drop(self._tokens);
        let _ = self.session.close().wait();
    }
}

/// Takes one sample of `/joint_states` into `s`: the angle of each joint of `wanted` it
/// names. Another type, a malformed message or a duplicate is counted and dropped.
fn take(s: &mut Sensed, wanted: &[String], key: &str, payload: &[u8], attachment: Option<&[u8]>) {
    let (dds_name, hash) = type_of_key(key);
    if (dds_name, hash) != (JOINT_STATE.dds_name, JOINT_STATE.hash) {
        s.counts.refused += 1;
        if !std::mem::replace(&mut s.foreign_said, true) {
            tracing::warn!(
                "{JOINT_STATES}: refused a sample of {dds_name} {hash}: the arm reads {}",
                expected()
            );
        }
        return;
    }
    let (Some((names, positions)), Some((seq, _, gid))) =
        (decode_joint_state(payload), attachment.and_then(attachment_of))
    else {
        s.counts.malformed += 1;
        return;
    };
    if !s.seen.fresh(gid, seq) {
        s.counts.duplicate += 1;
        return;
    }
    let now = Instant::now();
    let mut any = false;
    for (slot, name) in s.theta.iter_mut().zip(wanted) {
        if let Some(&angle) = names.iter().position(|n| n == name).and_then(|i| positions.get(i))
            && angle.is_finite()
        {
            *slot = Some((angle, now));
            any = true;
        }
    }
    if any {
        s.counts.taken += 1;
    } else {
        s.counts.not_taken += 1;
    }
}

fn expected() -> String {
    let MessageType { dds_name, hash } = JOINT_STATE;
    format!("{dds_name} {hash}")
}

/// The names and positions of a CDR `sensor_msgs/msg/JointState`, `None` unless well formed.
pub fn decode_joint_state(payload: &[u8]) -> Option<(Vec<String>, Vec<f64>)> {
    let mut r = CdrReader::begin(payload)?;
    // The header: its stamp and frame id.
    r.int32()?;
    r.uint32()?;
    r.string()?;
    let n = r.sequence_len(5)?;
    let names = (0..n).map(|_| r.string()).collect::<Option<Vec<_>>>()?;
    let mut doubles = || {
        let m = r.sequence_len(8)?;
        (0..m).map(|_| r.float64()).collect::<Option<Vec<_>>>()
    };
    let positions = doubles()?;
    // Velocities and efforts are not used, but a message must hold them to be well formed.
    doubles()?;
    doubles()?;
    Some((names, positions))
}

/// The data of a CDR `std_msgs/msg/Float64MultiArray` (its layout read past), `None` unless
/// well formed.
pub fn decode_float64_multi_array(payload: &[u8]) -> Option<Vec<f64>> {
    let mut r = CdrReader::begin(payload)?;
    // The layout: each dimension's label, size and stride, then the data offset.
    let dims = r.sequence_len(12)?;
    for _ in 0..dims {
        r.string()?;
        r.uint32()?;
        r.uint32()?;
    }
    r.uint32()?;
    let n = r.sequence_len(8)?;
    (0..n).map(|_| r.float64()).collect()
}

/// Appends a `std_msgs/msg/Float64MultiArray` of `data` with an empty layout, as a forward
/// command controller takes it (its layout is not read).
pub fn encode_float64_multi_array(out: &mut Vec<u8>, data: &[f64]) {
    let mut w = CdrWriter::begin(out);
    w.sequence_len(0);
    w.uint32(0);
    w.sequence_len(data.len());
    for &v in data {
        w.float64(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::attachment;
    use acrl_shared::ros2::standard::encode_joint_state;

    fn joint_state(names: &[&str], positions: &[f64]) -> Vec<u8> {
        let names: Vec<String> = names.iter().map(|n| n.to_string()).collect();
        let mut out = Vec::new();
        encode_joint_state(&mut out, 1, &names, positions, &[]);
        out
    }

    #[test]
    fn a_joint_state_reads_back_by_name() {
        let msg = joint_state(&["wrist", "elbow"], &[0.1, 0.7]);
        assert_eq!(
            decode_joint_state(&msg),
            Some((vec!["wrist".to_string(), "elbow".to_string()], vec![0.1, 0.7]))
        );
        for cut in [3, 10, msg.len() - 1] {
            assert_eq!(decode_joint_state(&msg[..cut]), None, "cut at {cut}");
        }
    }

    #[test]
    fn the_goals_are_an_empty_layout_then_the_data() {
        let mut out = Vec::new();
        encode_float64_multi_array(&mut out, &[0.5, -1.0]);
        // Header, dim count, data_offset, data count, padding to 8, two doubles.
        assert_eq!(out.len(), 4 + 4 + 4 + 4 + 4 + 16);
        assert_eq!(&out[12..16], &2u32.to_le_bytes());
        assert_eq!(&out[20..28], &0.5f64.to_le_bytes());
    }

    #[test]
    fn each_joint_takes_its_own_angle_and_bad_samples_are_counted() {
        let wanted = vec!["elbow".to_string(), "wrist".to_string()];
        let mut s = Sensed { theta: vec![None; 2], ..Sensed::default() };
        let key = ros2::topic_keyexpr(0, JOINT_STATES, &JOINT_STATE);
        let at = |seq| attachment(seq, 0, &[3; 16]).to_bytes().to_vec();
        let msg = joint_state(&["shoulder", "wrist", "elbow"], &[9.0, 0.2, 0.6]);
        take(&mut s, &wanted, &key, &msg, Some(&at(1)));
        assert_eq!(s.theta.iter().map(|t| t.map(|(a, _)| a)).collect::<Vec<_>>(), [Some(0.6), Some(0.2)]);
        take(&mut s, &wanted, &key, &msg, Some(&at(1)));
        take(&mut s, &wanted, &key, &msg[..9], Some(&at(2)));
        take(&mut s, &wanted, &key, &msg, None);
        take(
            &mut s,
            &wanted,
            "0/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_00",
            &msg,
            Some(&at(3)),
        );
        take(&mut s, &wanted, &key, &joint_state(&["hand"], &[1.0]), Some(&at(4)));
        let c = s.counts;
        assert_eq!((c.taken, c.duplicate, c.malformed, c.refused, c.not_taken), (1, 1, 2, 1, 1));
    }
}
