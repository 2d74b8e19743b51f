//! `acrl report DIR`: the figures of a run folder, as PNG files in `DIR/report/`:
//!
//! - `latency_distribution.png`: every histogram of `DIR/latency/*.hgrm` as an HdrHistogram
//!   percentile distribution, with the deadline of `summary.json` drawn in;
//! - `latency_timeseries.png`: from the recording (every segment of it, as one), per tick, the time from sensing to the
//!   learner publishing the action (the recorded stamps; the arm's `sense_to_act` adds the
//!   action's hop to the arm), and how late each tick started (realtime) or how long each tick
//!   took (lockstep);
//! - `learning.png`: the paper's Figure 2 panels (accumulated reward, target and actual angle
//!   with the threshold band, `mu` and `sigma`) from the recording.
//!
//! A folder without a recording still gets the latency distribution.

pub mod error;
pub mod hgrm;
pub mod plots;

#[cfg(test)]
mod tests;

use crate::plots::TickRecord;
use crate::record::{RecordError, TopicData, read_segments, segments};
use acrl_arm::JointVec;
use acrl_shared::messages::Header;
use acrl_shared::{Config, Mode};
pub use error::ReportError;
use hgrm::Hgrm;
use plots::{Curve, Level, Panel};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The histogram drawn first and named in the title.
const PRIMARY: &str = "sense_to_act";

/// Draws every figure of run folder `dir` into `dir/report/` and returns the files written.
/// Errors name the file at fault.
pub fn run(dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    if !dir.is_dir() {
        return Err(ReportError::NoFolder(dir.to_path_buf()));
    }
    let summary = crate::pipeline::summary::read(dir)?;
    let cfg = read_config(&dir.join("config.toml"))?;
    let hists = read_histograms(&dir.join("latency"))?;
    let recording = segments(dir);
    if hists.is_empty() && recording.is_empty() {
        return Err(ReportError::Nothing(dir.to_path_buf()));
    }
    let out = dir.join("report");
    std::fs::create_dir_all(&out).map_err(|source| ReportError::Io {
        path: out.clone(),
        what: "cannot create",
        source,
    })?;

    let run_name = summary
        .as_ref()
        .map(|s| s.run.clone())
        .unwrap_or_else(|| dir.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned()));
    let mode = cfg.as_ref().map(|c| c.run.mode).or_else(|| summary.as_ref().map(|s| s.mode));
    let deadline_ns = summary
        .as_ref()
        .and_then(|s| s.deadline_ns)
        .or_else(|| cfg.as_ref().map(|c| (c.run.deadline_ms * 1e6) as u64));
    let deadline: Vec<Level> = deadline_ns
        .map(|ns| Level {
            label: format!("deadline {}", plots::us_label(ns as f64 / 1e3)),
            value_us: ns as f64 / 1e3,
        })
        .into_iter()
        .collect();
    let mode_name = mode.map_or("unknown mode", Mode::name);

    let mut written = Vec::new();
    if !hists.is_empty() {
        // An empty histogram (a hop that carried nothing) has no curve; its name stays in the
        // legend so that it is not mistaken for a missing file.
        let curves: Vec<Curve> = hists.iter().map(curve).collect();
        let path = out.join("latency_distribution.png");
        let title = format!("Latency distribution: {run_name} ({mode_name})");
        plots::latency_distribution(&path, &title, &curves, &deadline)?;
        written.push(path);
    }

    if !recording.is_empty() {
        let ticks = read_ticks(&recording)?;
        let rate_hz = cfg.as_ref().map_or(33.0, |c| c.run.rate_hz);
        let path = out.join("latency_timeseries.png");
        let title = format!("Per-tick latency: {run_name} ({mode_name}, from its recording)");
        plots::timeseries(&path, &title, &timeseries_panels(&ticks, mode, rate_hz, &deadline))?;
        written.push(path);
        let threshold = cfg.as_ref().map_or(Config::paper().reward.threshold, |c| c.reward.threshold);
        let path = out.join("learning.png");
        let names: Vec<String> = match &cfg {
            Some(c) => c.joints().iter().map(|j| j.name.clone()).collect(),
            None => (0..ticks.first().map_or(1, |t| t.joints)).map(|j| format!("joint {j}")).collect(),
        };
        crate::plots::figure2(&path, &learning(&ticks), threshold, &names)?;
        written.push(path);
    } else {
        eprintln!("acrl report: {}: no recording, so no per-tick or learning plots", dir.display());
    }
    Ok(written)
}

/// The run's resolved configuration; `None` if there is no such file.
fn read_config(path: &Path) -> Result<Option<Config>, ReportError> {
    match std::fs::read_to_string(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(ReportError::Io { path: path.to_path_buf(), what: "cannot read", source }),
        Ok(text) => Ok(Some(Config::from_resolved(&text, &path.display().to_string())?)),
    }
}

/// Every `*.hgrm` of `dir`, sense-to-act first, then by name; none if there is no such folder.
fn read_histograms(dir: &Path) -> Result<Vec<Hgrm>, ReportError> {
    let entries = match std::fs::read_dir(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => return Err(ReportError::Io { path: dir.to_path_buf(), what: "cannot list", source }),
        Ok(entries) => entries,
    };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "hgrm"))
        .collect();
    paths.sort();
    let mut hists = paths.iter().map(|p| Hgrm::read(p)).collect::<Result<Vec<_>, _>>()?;
    hists.sort_by_key(|h| h.name != PRIMARY);
    Ok(hists)
}

/// A histogram's curve, labelled with its name and tail.
pub fn curve(h: &Hgrm) -> Curve {
    curve_as(h, &h.name)
}

/// A histogram's curve, labelled `label` and its tail.
pub fn curve_as(h: &Hgrm, label: &str) -> Curve {
    if h.total_count == 0 {
        return Curve { label: format!("{label}: empty"), points: Vec::new() };
    }
    Curve {
        label: format!(
            "{label}: p50 {}, p99.9 {}, max {} (n = {})",
            plots::us_label(h.value_at(0.5)),
            plots::us_label(h.value_at(0.999)),
            plots::us_label(h.max_us),
            h.total_count
        ),
        points: h.curve(),
    }
}

/// One tick of a recording: the joint state, and the action and reward of the same tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickRow {
    /// The tick.
    pub seq: u64,
    /// When the arm sensed it, ns.
    pub t_sense_ns: u64,
    /// Each joint's angle.
    pub theta: JointVec,
    /// Each joint's target angle.
    pub target: JointVec,
    /// How many joints.
    pub joints: usize,
    /// When the learner published the tick's action, ns, with each joint's `a`, `mu`, `sigma`;
    /// `None` if the recording has no action for the tick.
    pub action: Option<(u64, JointVec, JointVec, JointVec)>,
    /// The tick's total reward (the whole arm's: the mean of the joints'), if recorded.
    pub reward: Option<f64>,
}

/// The first `joints` values of the per-joint field `field` (`theta` -> `theta[0]`, ...) of
/// message `i`.
fn joint_values(
    data: &TopicData,
    i: usize,
    field: &'static str,
    joints: usize,
    path: &Path,
) -> Result<JointVec, ReportError> {
    let mut v = JointVec::zeros();
    for (j, out) in v.iter_mut().enumerate().take(joints) {
        *out = data
            .value(i, &format!("{field}[{j}]"))
            .and_then(|x| x.as_f64())
            .ok_or_else(|| missing(data, field, "numeric", path))?;
    }
    Ok(v)
}

fn column_u64(data: &TopicData, field: &'static str, path: &Path) -> Result<Vec<u64>, ReportError> {
    data.column_u64(field).ok_or_else(|| missing(data, field, "integer", path))
}

fn missing(data: &TopicData, field: &'static str, kind: &'static str, path: &Path) -> ReportError {
    ReportError::Field { path: path.to_path_buf(), topic: data.topic.clone(), field, kind }
}

/// Every tick of a recording made of `segments` (in order), joined by sequence number; the end
/// marks are left out, and a tick is taken once.
pub fn read_ticks(segments: &[PathBuf]) -> Result<Vec<TickRow>, ReportError> {
    let first = segments.first().cloned().unwrap_or_default();
    let path = first.as_path();
    let topics = read_segments(segments, &["joint_state", "action", "reward"])?;
    let topic = |name: &str| {
        topics.get(name).ok_or_else(|| RecordError::NoTopic { path: path.to_path_buf(), topic: name.into() })
    };
    let (js, act, rew) = (topic("joint_state")?, topic("action")?, topic("reward")?);

    let marks = u64::from(Header::END | Header::WARMUP);
    let a_seq = column_u64(act, "seq", path)?;
    let a_pub = column_u64(act, "t_pub_ns", path)?;
    let a_flags = column_u64(act, "flags", path)?;
    let a_joints = column_u64(act, "joints", path)?;
    let mut actions = BTreeMap::new();
    for i in (0..a_seq.len()).filter(|&i| a_flags[i] & marks == 0) {
        let n = a_joints[i] as usize;
        let values = |f| joint_values(act, i, f, n, path);
        actions.insert(a_seq[i], (a_pub[i], values("a")?, values("mu")?, values("sigma")?));
    }
    let (r_seq, r_joints) = (column_u64(rew, "seq", path)?, column_u64(rew, "joints", path)?);
    let mut rewards = BTreeMap::new();
    for i in 0..r_seq.len() {
        let n = (r_joints[i] as usize).max(1);
        let total = joint_values(rew, i, "total", n, path)?;
        let parts: Vec<acrl_reward::RewardParts> = total
            .iter()
            .take(n)
            .map(|&t| acrl_reward::RewardParts { total: t, env: 0.0, human: 0.0 })
            .collect();
        rewards.insert(r_seq[i], acrl_reward::RewardParts::mean_of(&parts).total);
    }

    let seq = column_u64(js, "seq", path)?;
    let t_origin = column_u64(js, "t_origin_ns", path)?;
    let flags = column_u64(js, "flags", path)?;
    let joints = column_u64(js, "joints", path)?;
    // A tick in two segments (a recorder restarted before its last chunk was durable) is
    // taken once.
    let mut seen = std::collections::BTreeSet::new();
    let mut rows = Vec::with_capacity(seq.len());
    for i in (0..seq.len()).filter(|&i| flags[i] & marks == 0 && seen.insert(seq[i])) {
        let n = joints[i] as usize;
        rows.push(TickRow {
            seq: seq[i],
            t_sense_ns: t_origin[i],
            theta: joint_values(js, i, "theta", n, path)?,
            target: joint_values(js, i, "target", n, path)?,
            joints: n,
            action: actions.get(&seq[i]).copied(),
            reward: rewards.get(&seq[i]).copied(),
        });
    }
    Ok(rows)
}

/// The two panels of the time series: sense to action published, and the tick's start
/// (lateness against the schedule in realtime, the interval since the last tick in lockstep).
fn timeseries_panels(ticks: &[TickRow], mode: Option<Mode>, rate_hz: f64, deadline: &[Level]) -> Vec<Panel> {
    let us = |ns: u64| ns as f64 / 1e3;
    let sense_to_pub = ticks
        .iter()
        .filter_map(|t| t.action.map(|(t_pub, ..)| (t.seq, us(t_pub.saturating_sub(t.t_sense_ns)))))
        .collect();
    let first = Panel {
        title: "sense to action published by the learner (recorded stamps; the arm's sense_to_act adds the \
                action's hop to the arm)"
            .into(),
        points: sense_to_pub,
        levels: deadline.to_vec(),
    };
    let second = if mode == Some(Mode::Realtime) {
        let period = 1e9 / rate_hz;
        // The schedule's origin is not recorded: the earliest start relative to it stands in,
        // so lateness is measured against the punctual-most tick.
        let offset = |t: &TickRow| t.t_sense_ns as f64 - t.seq as f64 * period;
        let origin = ticks.iter().map(offset).fold(f64::INFINITY, f64::min);
        Panel {
            title: "tick start lateness against the schedule (relative to the most punctual tick)".into(),
            points: ticks.iter().map(|t| (t.seq, (offset(t) - origin) / 1e3)).collect(),
            levels: vec![Level {
                label: format!("one period ({})", plots::us_label(period / 1e3)),
                value_us: period / 1e3,
            }],
        }
    } else {
        Panel {
            title: "tick interval (sense to next sense)".into(),
            points: ticks
                .windows(2)
                .map(|w| (w[1].seq, us(w[1].t_sense_ns.saturating_sub(w[0].t_sense_ns))))
                .collect(),
            levels: Vec::new(),
        }
    };
    vec![first, second]
}

/// Figure 2's input from the recorded ticks: a tick without an action keeps the last `mu` and
/// `sigma` and acts 0, one without a reward gets 0.
pub fn learning(ticks: &[TickRow]) -> Vec<TickRecord> {
    let (mut mu, mut sigma) = (JointVec::zeros(), JointVec::zeros());
    ticks
        .iter()
        .map(|t| {
            let a = match t.action {
                Some((_, a, m, s)) => {
                    (mu, sigma) = (m, s);
                    a
                }
                None => JointVec::zeros(),
            };
            let reward = t.reward.unwrap_or(0.0);
            TickRecord { theta: t.theta, target: t.target, reward, a, mu, sigma, h: None, joints: t.joints }
        })
        .collect()
}
