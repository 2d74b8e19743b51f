//! Several joints at once, and the paper's one joint kept as it was: the default run gives the
//! digests, MAEs and recorded values it gave before the joints were added; runs of two and
//! three joints are their in-process experiment to the bit, through restarts.

use crate::common;

use acrl::experiment::trial::run_trial;
use acrl::record::read_topics;
use acrl_reward::RewardSource;
use acrl_shared::Config;
use common::{acrl, isolated, leftovers, succeeded};
use serde_json::Value;
use std::path::Path;

/// The learner digest and MAEs of the paper's one joint, seed 1, 40,000 ticks, per condition,
/// as the build before the joints were added gave them (`acrl experiment`'s first trial).
const ONE_JOINT: [(&str, &str, f64, f64); 4] = [
    (
        "fixed",
        "2128448d11d6f38700a3daca35478f07ac4fb3b297d6001bbdea31bbd4921ac6",
        0.16917705076196435,
        0.09103513059524475,
    ),
    (
        "relative",
        "ce8be545fcfed0e9588a7927f07cb536e8cc4904ec95d9f6426882a6af6099ba",
        0.11830840323487417,
        0.07565911424467442,
    ),
    (
        "human",
        "e1d8d77913a05221d857a68c9a5131fbe9366051eb90e259a1ba4fbbcf7f69ca",
        0.41314241960369363,
        0.3890618474219483,
    ),
    (
        "fixed+human",
        "f895065ef65f742dec0281e316c286e16720db132b5ce1a7518c513851a7e8c0",
        0.17397862349269388,
        0.11138931540805083,
    ),
];

#[test]
fn the_paper_joint_learns_to_the_bit_as_before_the_joints() {
    let cfg = Config::paper();
    for (name, digest, mae_all, mae_last5k) in ONE_JOINT {
        let source: RewardSource = name.parse().unwrap();
        let out = run_trial(&cfg, source, 1, 40_000, |_, _| {});
        assert_eq!(out.learner_digest, digest, "{name}");
        assert_eq!((out.mae.mae_all, out.mae.mae_last5k), (mae_all, mae_last5k), "{name}");
        assert_eq!(out.joints, [out.mae], "one joint's MAEs are the arm's");
    }
}

/// FNV-1a, 64 bits: a hash of the recorded values that a test can hold as a constant.
fn fnv(hash: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *hash ^= u64::from(*b);
        *hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
}

/// Per topic, how many messages and a hash of their data values (not their times), joint 0's
/// for the per-joint fields: the values the recording of one joint held before the joints.
fn recorded_values(recording: &Path) -> Vec<(&'static str, usize, u64)> {
    let fields: [(&str, &[&str]); 6] = [
        ("joint_state", &["seq", "flags", "theta[0]", "target[0]", "misses"]),
        ("features", &["seq", "flags", "theta[0]", "s_emg[0]", "u_theta[0]", "u_emg[0]", "emg_age"]),
        ("reward", &["seq", "flags", "total[0]", "env[0]", "human[0]", "presses", "source", "generation"]),
        ("action", &["seq", "flags", "a[0]", "mu[0]", "sigma[0]", "delta[0]", "update", "hold"]),
        ("feedback", &["seq", "flags", "due_tick", "value", "kind", "source", "generation"]),
        ("emg", &["seq", "flags", "tick", "raw[0]", "raw[7]", "s_emg[0]", "closes_tick"]),
    ];
    let names: Vec<&str> = fields.iter().map(|(t, _)| *t).collect();
    let rec = read_topics(recording, &names).unwrap();
    fields
        .iter()
        .map(|(topic, fields)| {
            let data = &rec[*topic];
            let mut hash = 0xcbf2_9ce4_8422_2325u64;
            for m in &data.messages {
                for f in *fields {
                    let v = m.get(&data.definition, f).unwrap_or_else(|| panic!("/{topic}: no {f}"));
                    let bits = v.as_u64().unwrap_or_else(|| v.as_f64().unwrap().to_bits());
                    fnv(&mut hash, &bits.to_le_bytes());
                }
                if *topic == "features" {
                    let n = m.get(&data.definition, "n_active[0]").unwrap().as_u64().unwrap();
                    for i in 0..n {
                        let a = m.get(&data.definition, &format!("active[{i}]")).unwrap().as_u64().unwrap();
                        fnv(&mut hash, &a.to_le_bytes());
                    }
                }
            }
            (*topic, data.messages.len(), hash)
        })
        .collect()
}

#[test]
fn the_default_run_records_what_it_recorded_before_the_joints() {
    let _g = isolated();
    let dir = common::scratch("default");
    let out = acrl(&["run", "--steps", "3000", "--quiet", "--name", "default1", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    succeeded(&out, "acrl run");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["learner_digest"], "737e403d1186d8f0c5e89d8a6e8aa8229eca28f4c5e97edf5f936591ff2014dd");
    assert_eq!(s["mae_all"], 0.3541178014891471);
    // The values were checked equal to the earlier build's recording, decoded by the official
    // reader (mcap-ros2-support), field for field; these hashes hold them.
    let values = recorded_values(&dir.join("recording.mcap"));
    let want: [(&str, usize, u64); 6] = [
        ("joint_state", 3001, 4618164504147374740),
        ("features", 3000, 2543503146775478060),
        ("reward", 3000, 17968125239522984071),
        ("action", 3000, 6602786788549338451),
        ("feedback", 3156, 4215261560978815106),
        ("emg", 18176, 6671631962234733071),
    ];
    assert_eq!(values, want);
    assert_eq!(leftovers(), Vec::<String>::new());
}
