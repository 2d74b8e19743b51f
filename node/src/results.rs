//! What each role reports when its work ends (`results/<role>.json`): one typed report per
//! role, the fields every role has and those of its own, read back typed by the summary.

use super::rt::RtObtained;
pub use crate::device_report::{
    DeviceFault, MyoReport, NaoReport, RemoteEmgReport, ReplayReport, Ros2ArmReport, ServoReport,
};
use acrl_shared::latency::LatencySummary;
use acrl_shared::process::RssProbe;
use acrl_shared::storage::{self, NoSpace};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The version of the results files' layout; a reader refuses another.
pub const RESULTS_SCHEMA: u32 = 1;

/// A role's results file: what every role reports, and `of_role`, what this role reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoleReport<T> {
    /// [`RESULTS_SCHEMA`].
    pub schema_version: u32,
    /// The role's name.
    pub role: String,
    /// The process that wrote it.
    pub pid: u32,
    /// Its generation.
    pub generation: u32,
    /// Ticks it completed (the recorder: messages it wrote; a keyboard: ticks it saw).
    pub ticks: u64,
    /// Its inbound hop latencies (and the arm's sense-to-act), by histogram name.
    pub latency_ns: BTreeMap<String, LatencySummary>,
    /// What it obtained of its `[realtime]` settings; a node not built here (a user's Python
    /// process) does not report it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realtime: Option<RtObtained>,
    /// Its resident memory after warm-up and at the end, if it sampled it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rss_kib: Option<RssProbe>,
    /// What this role reports of its own.
    #[serde(flatten)]
    pub of_role: T,
}

impl<T> RoleReport<T> {
    /// The fields every role has, and this role's own apart.
    pub fn into_parts(self) -> (RoleReport<()>, T) {
        let RoleReport {
            schema_version,
            role,
            pid,
            generation,
            ticks,
            latency_ns,
            realtime,
            rss_kib,
            of_role,
        } = self;
        let common = RoleReport {
            schema_version,
            role,
            pid,
            generation,
            ticks,
            latency_ns,
            realtime,
            rss_kib,
            of_role: (),
        };
        (common, of_role)
    }
}

/// A figure that is not a number (a mean over no ticks) is written as `null`: it reads back
/// as NaN.
fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The arm's results: the tracking error, the clock and the joint's backend.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ArmResults {
    #[serde(deserialize_with = "nan_if_null")]
    pub mae_all: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub mae_last10k: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub mae_last5k: f64,
    /// Each joint's MAEs (the ones above are the whole arm's, their mean).
    #[serde(default)]
    pub joints: Vec<JointMae>,
    pub deadline_ns: u64,
    pub deadline_misses: u64,
    pub held_ticks: u64,
    #[serde(deserialize_with = "nan_if_null")]
    pub elapsed_s: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub steps_per_second: f64,
    pub interrupted: bool,
    /// `devices.arm`.
    pub device: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo: Option<ServoReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nao: Option<NaoReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ros2: Option<Ros2ArmReport>,
    #[serde(default, flatten)]
    pub fault: DeviceFault,
}

/// One joint's MAEs.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointMae {
    pub name: String,
    #[serde(deserialize_with = "nan_if_null")]
    pub mae_all: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub mae_last10k: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub mae_last5k: f64,
}

impl JointMae {
    /// The MAEs of the joint `name`.
    pub fn new(name: &str, m: acrl_arm::Mae) -> Self {
        Self {
            name: name.to_string(),
            mae_all: m.mae_all,
            mae_last10k: m.mae_last10k,
            mae_last5k: m.mae_last5k,
        }
    }
}

/// The EMG role's results.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EmgResults {
    pub samples: u64,
    /// `devices.emg`.
    pub device: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub myo: Option<MyoReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<ReplayReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remote: Option<RemoteEmgReport>,
    #[serde(default, flatten)]
    pub fault: DeviceFault,
}

/// The features role's results.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FeaturesResults {
    /// Ticks coded with EMG older than the tick (realtime).
    pub stale_emg_ticks: u64,
}

/// The reward role's results.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RewardResults {
    /// Presses its rewards carried.
    pub presses: u64,
    /// Its reward source.
    pub source: String,
}

/// The learner's results.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LearnerResults {
    pub learner_digest: String,
    pub updates: u64,
    pub skipped_updates: u64,
    pub held_for_stale_emg: u64,
    /// Rewards that were NaN or infinite: their updates were skipped.
    #[serde(default)]
    pub non_finite_rewards: u64,
}

/// The simulated teacher's results.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TeacherResults {
    pub presses: u64,
    /// Judgements not made because `H` was sure of the action (`feedback.ask = "uncertain"`).
    #[serde(default)]
    pub spared: u64,
}

/// A person's keyboard process's results.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyboardResults {
    pub presses_positive: u64,
    pub presses_negative: u64,
    pub last_tick: Option<u64>,
    /// How the person left: `quit key`, `ctrl-c`, `run ended`, `terminated`, `swapped out`.
    pub exit: String,
    /// Ticks on which feedback was asked for (`feedback.ask = "uncertain"`), and the presses
    /// given while it was.
    #[serde(default)]
    pub asked_ticks: u64,
    #[serde(default)]
    pub presses_asked: u64,
    pub frames: u64,
    #[serde(deserialize_with = "nan_if_null")]
    pub frames_per_second: f64,
}

/// The recorder's results: the segments this process wrote.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RecordResults {
    pub segments: Vec<SegmentReport>,
}

/// A run's recording, over all its segments.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RecordingReport {
    /// Messages written per topic (without the slash), over every segment.
    pub messages: BTreeMap<String, u64>,
    /// Samples missing from the recording, over every segment.
    pub dropped: u64,
    /// The segments, in the order they were written.
    pub segments: Vec<SegmentReport>,
}

/// One segment of a run's recording.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SegmentReport {
    pub path: String,
    /// The first and last tick it holds (none: it holds no tick).
    pub first_tick: Option<u64>,
    pub last_tick: Option<u64>,
    /// Messages it holds, of every topic.
    pub messages: u64,
    /// Samples it found missing.
    pub dropped: u64,
    /// Its recorder finished it. A segment finished by the next recorder or at the run's end
    /// lost its writer's last, unfinished chunk (which, in lockstep, the next segment holds).
    pub complete: bool,
}

/// Why a results file (or another versioned JSON file of a run) could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    #[error("{path}: cannot read: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a file of this build's layout: {source}")]
    Decode { path: PathBuf, source: serde_json::Error },
    #[error("{path}: schema version {found}, this build reads {expected}")]
    Schema { path: PathBuf, found: u32, expected: u32 },
    #[error("{path}: cannot write: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    NoSpace(#[from] NoSpace),
}

impl ResultsError {
    /// A failed write of `path`: for lack of space, or otherwise.
    pub fn write(path: &Path, source: std::io::Error) -> Self {
        match storage::no_space(path, &source) {
            Some(full) => Self::NoSpace(full),
            None => Self::Write { path: path.to_path_buf(), source },
        }
    }
}

/// Writes `value` as pretty JSON to `path` atomically ([`storage::write_atomic`]): a reader
/// sees the old file or the new one, never a partial one. Every JSON file of a run, of a
/// bench and of a study is written by it.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), ResultsError> {
    let json = serde_json::to_string_pretty(value).expect("plain data serializes");
    storage::write_atomic(path, (json + "\n").as_bytes()).map_err(|e| ResultsError::write(path, e))
}

/// The results file of `role` in run folder `dir`.
pub fn results_path(dir: &Path, role: &str) -> PathBuf {
    dir.join("results").join(format!("{role}.json"))
}

/// Reads the results of `role` in run folder `dir`; `Ok(None)` if it wrote none.
pub fn read_report<T: DeserializeOwned>(
    dir: &Path,
    role: &str,
) -> Result<Option<RoleReport<T>>, ResultsError> {
    read_versioned(&results_path(dir, role), RESULTS_SCHEMA)
}

/// Reads the JSON file `path` whose `schema_version` must be `schema`; `Ok(None)` if there is
/// no such file.
pub fn read_versioned<T: DeserializeOwned>(path: &Path, schema: u32) -> Result<Option<T>, ResultsError> {
    let path = path.to_path_buf();
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(ResultsError::Read { path, source }),
    };
    // The version first: a file of another layout is refused as such, not for a missing field.
    #[derive(Deserialize)]
    struct Version {
        schema_version: u32,
    }
    match serde_json::from_str::<Version>(&text) {
        Ok(v) if v.schema_version != schema => {
            return Err(ResultsError::Schema { path, found: v.schema_version, expected: schema });
        }
        Ok(_) => {}
        Err(source) => return Err(ResultsError::Decode { path, source }),
    }
    serde_json::from_str(&text).map(Some).map_err(|source| ResultsError::Decode { path, source })
}

/// Writes `report` as the results of its role in run folder `dir`.
pub fn write_report<T: Serialize>(dir: &Path, report: &RoleReport<T>) -> Result<(), ResultsError> {
    let path = results_path(dir, &report.role);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|e| ResultsError::write(&path, e))?;
    }
    write_json(&path, report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use acrl_shared::realtime::RoleRealtime;

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("acrl-results-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn obtained() -> RtObtained {
        RtObtained {
            role: "arm".into(),
            requested: RoleRealtime::default(),
            policy: "other".into(),
            priority: 0,
            cpus: vec![0, 1],
            mlockall: "none".into(),
            locked_kib: 0,
            prefaulted_kib: 0,
            wakeup_latency_us: None,
            refused: Vec::new(),
        }
    }

    fn arm_report() -> RoleReport<ArmResults> {
        RoleReport {
            schema_version: RESULTS_SCHEMA,
            role: "arm".into(),
            pid: 7,
            generation: 1,
            ticks: 0,
            latency_ns: BTreeMap::new(),
            realtime: Some(obtained()),
            rss_kib: None,
            of_role: ArmResults { mae_all: f64::NAN, device: "sim".into(), ..Default::default() },
        }
    }

    #[test]
    fn a_report_reads_back_as_written_and_no_mean_reads_as_nan() {
        let dir = temp_dir("round-trip");
        write_report(&dir, &arm_report()).unwrap();
        let text = std::fs::read_to_string(results_path(&dir, "arm")).unwrap();
        assert!(text.contains("\"mae_all\": null"), "{text}");
        assert!(!text.contains("servo") && !text.contains("device_fault"), "{text}");
        let back = read_report::<ArmResults>(&dir, "arm").unwrap().unwrap();
        assert!(back.of_role.mae_all.is_nan());
        assert_eq!((back.pid, back.generation, back.realtime), (7, 1, Some(obtained())));
        // Every role's common fields read alike, whatever it reports of its own.
        let (common, own) = read_report::<()>(&dir, "arm").unwrap().unwrap().into_parts();
        assert_eq!((common.role.as_str(), own), ("arm", ()));
        assert!(read_report::<ArmResults>(&dir, "learner").unwrap().is_none());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn another_layout_is_refused_naming_the_file() {
        let dir = temp_dir("schema");
        let mut report = arm_report();
        report.schema_version = RESULTS_SCHEMA + 1;
        write_report(&dir, &report).unwrap();
        let e = read_report::<ArmResults>(&dir, "arm").unwrap_err();
        assert!(matches!(e, ResultsError::Schema { found, .. } if found == RESULTS_SCHEMA + 1), "{e}");
        let path = results_path(&dir, "arm");
        assert!(e.to_string().starts_with(&format!("{}: schema version", path.display())), "{e}");
        std::fs::write(&path, "{\"role\": \"arm\"}").unwrap();
        let e = read_report::<ArmResults>(&dir, "arm").unwrap_err();
        assert!(matches!(e, ResultsError::Decode { .. }), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
