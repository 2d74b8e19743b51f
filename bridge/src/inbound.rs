//! What the bridge takes in from Zenoh, judged before anything reaches the run: a sample of
//! another type or type hash is refused (naming the topic and what it was), one that is not
//! well formed, a duplicate or an old one is dropped, and each is counted by topic. Nothing here
//! touches the run; the role sends on only what [`Judge::judge`] takes.

use crate::ros2::{FLOAT64, MessageType};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// A sample as Zenoh handed it over, with the moment it arrived.
#[derive(Debug, Clone)]
pub struct Received {
    /// Its key expression, `<domain>/<topic>/<type>/<hash>`.
    pub key: String,
    pub payload: Vec<u8>,
    pub attachment: Option<Vec<u8>>,
    /// When the bridge's callback took it (the monotonic clock, ns).
    pub at_ns: u64,
    /// The wall clock then (ns since the epoch), to compare with the sender's source time.
    pub wall_ns: i64,
}

/// What became of the samples of one topic.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TopicCounts {
    /// Taken and sent on into the run.
    pub taken: u64,
    /// Of another type or type hash than the topic's: refused.
    pub refused: u64,
    /// Not a well-formed message of the topic's type (or no rmw_zenoh attachment).
    pub malformed: u64,
    /// A sequence number already taken from the same publisher.
    pub duplicate: u64,
    /// Older than the age limit by its source time.
    pub old: u64,
    /// Well formed, but arriving while the run's feedback was not a person's.
    pub not_taken: u64,
    /// Lost because the bridge's queue was full.
    pub overflow: u64,
}

/// The verdict on one sample.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// A press of value `r_h`.
    Press(f64),
    /// Another type or type hash: the type and hash it came with.
    Foreign {
        dds_name: String,
        hash: String,
    },
    Malformed(&'static str),
    Duplicate,
    Old {
        age_ms: i64,
    },
}

/// The type and type hash a key expression `<domain>/<topic>/<type>/<hash>` names.
pub fn type_of_key(key: &str) -> (&str, &str) {
    let mut parts = key.rsplitn(3, '/');
    let hash = parts.next().unwrap_or("");
    (parts.next().unwrap_or(""), hash)
}

/// The last sequence number taken from each publisher (by its 16-byte id), so that a sample
/// delivered twice is taken once.
#[derive(Debug, Default)]
pub struct Seen(HashMap<[u8; 16], i64>);

impl Seen {
    /// Whether `seq` is newer than every number taken from publisher `gid`; it is then taken.
    pub fn fresh(&mut self, gid: [u8; 16], seq: i64) -> bool {
        if self.0.get(&gid).is_some_and(|&last| seq <= last) {
            return false;
        }
        self.0.insert(gid, seq);
        true
    }
}

/// Judges the samples of the feedback topic: `std_msgs/msg/Float64`, the press's value `r_h`.
pub struct Judge {
    expected: MessageType,
    max_age_ns: i64,
    seen: Seen,
}

impl Judge {
    /// A judge of presses that refuses those older than `max_age_ms` by their source time.
    pub fn presses(max_age_ms: u64) -> Self {
        Self {
            expected: FLOAT64,
            max_age_ns: (max_age_ms as i64).saturating_mul(1_000_000),
            seen: Seen::default(),
        }
    }

    /// The verdict on `r`, counted in `counts` unless it is a press (which the role counts as
    /// taken or not, by who gives the run's feedback then).
    pub fn judge(&mut self, r: &Received, counts: &mut TopicCounts) -> Verdict {
        let verdict = self.verdict(r);
        match verdict {
            Verdict::Press(_) => {}
            Verdict::Foreign { .. } => counts.refused += 1,
            Verdict::Malformed(_) => counts.malformed += 1,
            Verdict::Duplicate => counts.duplicate += 1,
            Verdict::Old { .. } => counts.old += 1,
        }
        verdict
    }

    fn verdict(&mut self, r: &Received) -> Verdict {
        let (dds_name, hash) = type_of_key(&r.key);
        if dds_name != self.expected.dds_name || hash != self.expected.hash {
            return Verdict::Foreign { dds_name: dds_name.into(), hash: hash.into() };
        }
        let Some(value) = float64_of(&r.payload) else {
            return Verdict::Malformed("not a CDR std_msgs/msg/Float64");
        };
        if !value.is_finite() {
            return Verdict::Malformed("not a finite number");
        }
        let Some((seq, source_ns, gid)) = r.attachment.as_deref().and_then(attachment_of) else {
            return Verdict::Malformed("no rmw_zenoh attachment (sequence number, source time, id)");
        };
        if !self.seen.fresh(gid, seq) {
            return Verdict::Duplicate;
        }
        let age_ns = r.wall_ns.saturating_sub(source_ns);
        if age_ns > self.max_age_ns {
            return Verdict::Old { age_ms: age_ns / 1_000_000 };
        }
        Verdict::Press(value)
    }
}

/// The value of a CDR-encoded `std_msgs/msg/Float64`: the encapsulation header (plain CDR, big
/// or little endian) and the double right after it, where CDR aligns it.
pub fn float64_of(payload: &[u8]) -> Option<f64> {
    let (header, body) = (payload.get(..4)?, payload.get(4..)?);
    let bytes: [u8; 8] = body.get(..8)?.try_into().ok()?;
    match (header[0], header[1]) {
        (0, 1) => Some(f64::from_le_bytes(bytes)),
        (0, 0) => Some(f64::from_be_bytes(bytes)),
        _ => None,
    }
}

/// The sequence number, source time and publisher id of an rmw_zenoh attachment.
pub fn attachment_of(bytes: &[u8]) -> Option<(i64, i64, [u8; 16])> {
    let z = zenoh::bytes::ZBytes::from(bytes.to_vec());
    zenoh_ext::z_deserialize::<(i64, i64, [u8; 16])>(&z).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::{attachment, topic_keyexpr};

    fn press(value: f64, seq: i64, source_ns: i64) -> Received {
        let mut payload = vec![0, 1, 0, 0];
        payload.extend_from_slice(&value.to_le_bytes());
        Received {
            key: topic_keyexpr(0, "/feedback", &FLOAT64),
            payload,
            attachment: Some(attachment(seq, source_ns, &[7; 16]).to_bytes().to_vec()),
            at_ns: 0,
            wall_ns: 1_000_000_000,
        }
    }

    #[test]
    fn a_well_formed_press_is_taken_once() {
        let (mut judge, mut n) = (Judge::presses(2000), TopicCounts::default());
        assert_eq!(judge.judge(&press(1.0, 1, 999_000_000), &mut n), Verdict::Press(1.0));
        assert_eq!(judge.judge(&press(1.0, 1, 999_000_000), &mut n), Verdict::Duplicate);
        assert_eq!(judge.judge(&press(-0.5, 2, 999_000_000), &mut n), Verdict::Press(-0.5));
        assert_eq!(judge.judge(&press(1.0, 1, 999_000_000), &mut n), Verdict::Duplicate);
        assert_eq!(n.duplicate, 2);
    }

    #[test]
    fn another_type_hash_is_refused_naming_it() {
        let (mut judge, mut n) = (Judge::presses(2000), TopicCounts::default());
        let mut r = press(1.0, 1, 999_000_000);
        r.key = "0/feedback/std_msgs::msg::dds_::Float64_/RIHS01_00".into();
        let v = judge.judge(&r, &mut n);
        assert_eq!(v, Verdict::Foreign { dds_name: FLOAT64.dds_name.into(), hash: "RIHS01_00".into() });
        r.key = "0/feedback/std_msgs::msg::dds_::Float32_/".to_string() + FLOAT64.hash;
        assert!(matches!(judge.judge(&r, &mut n), Verdict::Foreign { .. }));
        assert_eq!(n.refused, 2);
    }

    #[test]
    fn short_garbled_non_finite_or_unattached_samples_are_malformed() {
        let (mut judge, mut n) = (Judge::presses(2000), TopicCounts::default());
        let mut short = press(1.0, 1, 999_000_000);
        short.payload.truncate(9);
        let mut garbled = press(1.0, 2, 999_000_000);
        garbled.payload[1] = 9;
        let nan = press(f64::NAN, 3, 999_000_000);
        let mut bare = press(1.0, 4, 999_000_000);
        bare.attachment = None;
        for r in [short, garbled, nan, bare] {
            assert!(matches!(judge.judge(&r, &mut n), Verdict::Malformed(_)), "{r:?}");
        }
        assert_eq!(n.malformed, 4);
    }

    #[test]
    fn a_press_older_than_the_limit_is_dropped() {
        let (mut judge, mut n) = (Judge::presses(100), TopicCounts::default());
        assert_eq!(judge.judge(&press(1.0, 1, 800_000_000), &mut n), Verdict::Old { age_ms: 200 });
        assert_eq!(judge.judge(&press(1.0, 2, 950_000_000), &mut n), Verdict::Press(1.0));
        assert_eq!(n.old, 1);
    }

    #[test]
    fn big_endian_cdr_reads_the_same_value() {
        let mut payload = vec![0, 0, 0, 0];
        payload.extend_from_slice(&0.25f64.to_be_bytes());
        assert_eq!(float64_of(&payload), Some(0.25));
    }
}
