//! The run's `summary.json`, composed from what each role wrote into `results/` and from the
//! segments of its recording, and the latency table printed at the end of a run.

use super::results::{
    ArmResults, EmgResults, JointMae, LearnerResults, MyoReport, NaoReport, RecordingReport, RemoteEmgReport,
    ReplayReport, ResultsError, RoleReport, Ros2ArmReport, SegmentReport, ServoReport, read_report,
    read_versioned,
};
use super::rt::RtObtained;
use crate::record::segment;
use acrl_reward::RewardSource;
use acrl_shared::latency::{LatencySummary, latency_table};
use acrl_shared::services::Role;
use acrl_shared::{Config, HumanSource, Mode};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The role processes as (role, pid, restarts) for the summary.
pub struct Process {
    /// The role.
    pub role: Role,
    /// The process id of its last process.
    pub pid: u32,
    /// How often it was restarted.
    pub restarts: u32,
    /// Generations started (restarts and swaps).
    pub generations: u32,
}

/// The version of `summary.json`'s layout; a reader refuses another.
pub const SUMMARY_SCHEMA: u32 = 2;

/// A finished (or interrupted) run, as `summary.json` holds it. A figure its role did not
/// report (the run was interrupted before the role finished) is `null`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// [`SUMMARY_SCHEMA`].
    pub schema_version: u32,
    /// The run's name.
    pub run: String,
    pub mode: Mode,
    /// Ticks the arm completed.
    pub steps: u64,
    pub seed: u64,
    pub reward: RewardSource,
    pub human: HumanSource,
    pub mae_all: Option<f64>,
    pub mae_last10k: Option<f64>,
    pub mae_last5k: Option<f64>,
    /// Each joint's MAEs (the three above are the whole arm's: their mean).
    pub joints: Vec<JointMae>,
    pub learner_digest: Option<String>,
    pub steps_per_second: Option<f64>,
    pub deadline_ns: Option<u64>,
    pub deadline_misses: Option<u64>,
    /// Every role's latency histograms by name (the arm's sense-to-act and every inbound hop).
    pub latency_ns: BTreeMap<String, LatencySummary>,
    pub processes: Vec<ProcessSummary>,
    /// What each role's last process obtained of its `[realtime]` settings, by role name.
    pub realtime: BTreeMap<String, RtObtained>,
    pub recording: Option<RecordingReport>,
    pub devices: DevicesSummary,
    /// The fault of every device that was lost (each message names its device; several are
    /// joined by `; `).
    pub device_fault: Option<String>,
    /// The earliest tick a device was lost at.
    pub device_lost_at_tick: Option<u64>,
    pub interrupted: bool,
}

/// One role's processes over the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcessSummary {
    pub role: String,
    /// The process id of its last process.
    pub pid: u32,
    pub restarts: u32,
    /// Generations started (restarts and swaps).
    pub generations: u32,
}

/// The backends of the run, and what the roles said of the devices they used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DevicesSummary {
    /// `devices.arm`.
    pub arm: String,
    /// `devices.emg`.
    pub emg: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo: Option<ServoReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nao: Option<NaoReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ros2: Option<Ros2ArmReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub myo: Option<MyoReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<ReplayReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remote_emg: Option<RemoteEmgReport>,
}

/// The summary file of run folder `dir`.
pub fn summary_path(dir: &Path) -> PathBuf {
    dir.join("summary.json")
}

/// Reads the summary of run folder `dir`; `Ok(None)` if it has none.
pub fn read(dir: &Path) -> Result<Option<RunSummary>, ResultsError> {
    read_versioned(&summary_path(dir), SUMMARY_SCHEMA)
}

/// Why a run's summary could not be composed; each names the file or folder at fault.
#[derive(Debug, thiserror::Error)]
pub enum SummaryError {
    /// A role's results file could not be read.
    #[error(transparent)]
    Results(#[from] ResultsError),
    /// The arm, which always reports unless the run was interrupted first, wrote no results.
    #[error("{}: the arm wrote no results (see logs/arm.log)", results.display())]
    NoArmResults {
        /// The run's results folder.
        results: PathBuf,
    },
}

/// What the roles whose own figures the summary carries reported of their own.
#[derive(Default)]
struct Own {
    arm: Option<ArmResults>,
    emg: Option<EmgResults>,
    learner: Option<LearnerResults>,
}

/// Builds the summary of a finished (or interrupted) run. An unreadable results file is an
/// error naming it.
pub fn compose(
    cfg: &Config,
    name: &str,
    dir: &Path,
    processes: &[Process],
    interrupted: bool,
    recording: Option<RecordingReport>,
) -> Result<RunSummary, SummaryError> {
    let mut own = Own::default();
    let mut common: Vec<(Role, RoleReport<()>)> = Vec::new();
    for role in Role::EVERY {
        let report = match role {
            Role::Arm => read_split(dir, role, &mut own.arm),
            Role::Emg => read_split(dir, role, &mut own.emg),
            Role::Learner => read_split(dir, role, &mut own.learner),
            _ => read_split::<()>(dir, role, &mut None),
        }?;
        common.extend(report.map(|r| (role, r)));
    }
    // Interrupted before the arm started, a run did no step; otherwise the arm always reports.
    let steps = match common.iter().find(|(role, _)| *role == Role::Arm) {
        Some((_, arm)) => arm.ticks,
        None if interrupted => 0,
        None => {
            return Err(SummaryError::NoArmResults { results: dir.join("results") });
        }
    };
    let latency_ns = common.iter().flat_map(|(_, r)| r.latency_ns.clone()).collect();
    let realtime =
        common.iter().filter_map(|(role, r)| Some((role.name().to_string(), r.realtime.clone()?))).collect();
    let processes = processes
        .iter()
        .map(|p| ProcessSummary {
            role: p.role.name().to_string(),
            pid: p.pid,
            restarts: p.restarts,
            generations: p.generations,
        })
        .collect();
    let (device_fault, device_lost_at_tick) = device_faults(&own);
    let arm = own.arm.as_ref();
    Ok(RunSummary {
        schema_version: SUMMARY_SCHEMA,
        run: name.to_string(),
        mode: cfg.run.mode,
        steps,
        seed: cfg.run.seed,
        reward: cfg.run.reward,
        human: cfg.run.human,
        mae_all: arm.map(|a| a.mae_all),
        mae_last10k: arm.map(|a| a.mae_last10k),
        mae_last5k: arm.map(|a| a.mae_last5k),
        joints: arm.map(|a| a.joints.clone()).unwrap_or_default(),
        learner_digest: own.learner.as_ref().map(|l| l.learner_digest.clone()),
        steps_per_second: arm.map(|a| a.steps_per_second),
        deadline_ns: arm.map(|a| a.deadline_ns),
        deadline_misses: arm.map(|a| a.deadline_misses),
        latency_ns,
        processes,
        realtime,
        recording,
        devices: DevicesSummary {
            arm: cfg.devices.arm.to_string(),
            emg: cfg.devices.emg.to_string(),
            servo: arm.and_then(|a| a.servo.clone()),
            nao: arm.and_then(|a| a.nao.clone()),
            ros2: arm.and_then(|a| a.ros2.clone()),
            myo: own.emg.as_ref().and_then(|e| e.myo.clone()),
            replay: own.emg.as_ref().and_then(|e| e.replay.clone()),
            remote_emg: own.emg.as_ref().and_then(|e| e.remote.clone()),
        },
        device_fault,
        device_lost_at_tick,
        interrupted,
    })
}

/// The recording of run folder `dir`, over every segment (`None` if it has none): a segment
/// whose writer died (the recorder killed at the run's end, or given up) is finished first,
/// its last complete chunk kept. An error names the segment.
pub fn recording(dir: &Path) -> Result<Option<RecordingReport>, crate::record::RecordError> {
    let paths = segment::segments(dir);
    if paths.is_empty() {
        return Ok(None);
    }
    segment::remove_unfinished_recoveries(dir);
    let mut report = RecordingReport::default();
    for path in paths {
        match segment::finish(&path)? {
            segment::Finished::Whole => {}
            segment::Finished::Recovered(r) => {
                tracing::info!(
                    "finished {}: its last {} bytes were an unfinished chunk",
                    path.display(),
                    r.lost_bytes
                )
            }
            segment::Finished::Empty => continue,
        }
        let s = segment::read_segment(&path)?;
        let ticks = s.ticks();
        for (topic, t) in &s.facts.topics {
            *report.messages.entry(topic.clone()).or_default() += t.messages;
        }
        report.dropped += s.facts.dropped;
        report.segments.push(SegmentReport {
            path: path.display().to_string(),
            first_tick: ticks.map(|t| t.0),
            last_tick: ticks.map(|t| t.1),
            messages: s.facts.topics.values().map(|t| t.messages).sum(),
            dropped: s.facts.dropped,
            complete: s.complete,
        });
    }
    Ok(Some(report))
}

/// Reads the results of `role`, keeps its own figures in `own` and returns the rest.
fn read_split<T: DeserializeOwned>(
    dir: &Path,
    role: Role,
    own: &mut Option<T>,
) -> Result<Option<RoleReport<()>>, ResultsError> {
    let Some(report) = read_report::<T>(dir, role.name())? else { return Ok(None) };
    let (common, of_role) = report.into_parts();
    *own = Some(of_role);
    Ok(Some(common))
}

/// The faults of the devices that were lost, joined by `; `, and the earliest tick one was
/// lost at.
fn device_faults(own: &Own) -> (Option<String>, Option<u64>) {
    let faults = [own.arm.as_ref().map(|a| &a.fault), own.emg.as_ref().map(|e| &e.fault)];
    let mut messages = Vec::new();
    let mut lost_at: Option<u64> = None;
    for fault in faults.into_iter().flatten() {
        let Some(message) = &fault.device_fault else { continue };
        messages.push(message.as_str());
        lost_at = match (lost_at, fault.device_lost_at_tick) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
    }
    ((!messages.is_empty()).then(|| messages.join("; ")), lost_at)
}

/// The latency table of a summary: sense-to-act first (with the deadline misses), then every
/// hop.
pub fn table(summary: &RunSummary) -> String {
    const FIRST: &str = "sense_to_act";
    let latency = &summary.latency_ns;
    let mut rows: Vec<(&str, LatencySummary, Option<u64>)> = Vec::new();
    if let Some(s) = latency.get(FIRST) {
        rows.push((FIRST, *s, summary.deadline_misses));
    }
    rows.extend(latency.iter().filter(|(name, _)| *name != FIRST).map(|(name, s)| (name.as_str(), *s, None)));
    latency_table(&rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::results::{DeviceFault, RESULTS_SCHEMA, write_report};
    use serde::Serialize;

    fn report<T: Serialize>(dir: &Path, role: Role, ticks: u64, hop: &str, of_role: T) {
        let realtime = RtObtained {
            role: role.name().to_string(),
            requested: Default::default(),
            policy: "other".into(),
            priority: 0,
            cpus: vec![0],
            mlockall: "none".into(),
            locked_kib: 0,
            prefaulted_kib: 0,
            wakeup_latency_us: None,
            refused: Vec::new(),
        };
        let latency = LatencySummary { count: ticks, ..Default::default() };
        let report = RoleReport {
            schema_version: RESULTS_SCHEMA,
            role: role.name().to_string(),
            pid: 1,
            generation: 0,
            ticks,
            latency_ns: BTreeMap::from([(hop.to_string(), latency)]),
            realtime: Some(realtime),
            rss_kib: None,
            of_role,
        };
        write_report(dir, &report).unwrap();
    }

    #[test]
    fn the_summary_carries_every_key_of_its_layout_from_the_roles_reports() {
        let dir = std::env::temp_dir().join(format!("acrl-summary-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let lost = |tick| DeviceFault {
            device_fault: Some(format!("lost at {tick}")),
            device_lost_at_tick: Some(tick),
        };
        let arm = ArmResults { mae_all: 0.5, deadline_misses: 2, fault: lost(90), ..Default::default() };
        report(&dir, Role::Arm, 100, "sense_to_act", arm);
        report(&dir, Role::Emg, 300, "action-emg", EmgResults { fault: lost(40), ..Default::default() });
        let learner = LearnerResults { learner_digest: "abc".into(), ..Default::default() };
        report(&dir, Role::Learner, 100, "features-learner", learner);
        report(&dir, Role::Reward, 100, "joint_state-reward", ());
        let cfg = Config::paper();
        let procs = [Process { role: Role::Arm, pid: 1, restarts: 0, generations: 1 }];
        let s = compose(&cfg, "t", &dir, &procs, false, None).unwrap();
        let _ = std::fs::remove_dir_all(&dir);

        let v = serde_json::to_value(&s).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        let want = "schema_version run mode steps seed reward human mae_all mae_last10k mae_last5k joints \
                    learner_digest steps_per_second deadline_ns deadline_misses latency_ns processes \
                    realtime recording devices device_fault device_lost_at_tick interrupted";
        assert_eq!(keys, want.split_whitespace().collect::<Vec<_>>());
        assert_eq!((s.steps, s.mae_all, s.learner_digest.as_deref()), (100, Some(0.5), Some("abc")));
        assert_eq!(v["recording"], serde_json::Value::Null, "no recorder, no recording");
        assert_eq!(v["devices"], serde_json::json!({ "arm": "sim", "emg": "sim" }));
        assert_eq!(s.device_fault.as_deref(), Some("lost at 90; lost at 40"));
        assert_eq!(s.device_lost_at_tick, Some(40));
        assert_eq!(s.latency_ns.len(), 4);
        assert_eq!(s.realtime.keys().collect::<Vec<_>>(), ["arm", "emg", "learner", "reward"]);
        let table = table(&s);
        let first = table.lines().nth(1).unwrap();
        assert!(first.starts_with("sense_to_act"), "{table}");
    }
}
