//! What each role reports when its work ends (`results/<role>.json`): one typed report per
//! role, the fields every role has and those of its own, read back typed by the summary.

use super::rt::RtObtained;
pub use crate::devices::report::{DeviceFault, MyoReport, ReplayReport, ServoReport};
use acrl_shared::latency::LatencySummary;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The version of the results files' layout; a reader refuses another.
pub const RESULTS_SCHEMA: u32 = 1;

/// A role's results file: what every role reports, and `of_role`, what this role reports.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RoleReport<T> {
    /// [`RESULTS_SCHEMA`].
    pub schema_version: u32,
    /// The role's name.
    pub role: String,
    /// The process that wrote it.
    pub pid: u32,
    /// Its generation.
    pub generation: u32,
    /// Ticks (or, for emg, samples; for the recorder, messages) it completed.
    pub ticks: u64,
    /// Its inbound hop latencies (and the arm's sense-to-act), by histogram name.
    pub latency_ns: BTreeMap<String, LatencySummary>,
    /// What it obtained of its `[realtime]` settings.
    pub realtime: RtObtained,
    /// What this role reports of its own.
    #[serde(flatten)]
    pub of_role: T,
}

/// The arm's results: the tracking error, the clock and the joint's backend.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ArmResults {
    pub mae_all: f64,
    pub mae_last10k: f64,
    pub mae_last5k: f64,
    pub deadline_ns: u64,
    pub deadline_misses: u64,
    pub held_ticks: u64,
    pub elapsed_s: f64,
    pub steps_per_second: f64,
    pub interrupted: bool,
    /// `devices.arm`.
    pub device: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo: Option<ServoReport>,
    #[serde(default, flatten)]
    pub fault: DeviceFault,
}

/// The EMG role's results.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct EmgResults {
    pub samples: u64,
    /// `devices.emg`.
    pub device: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub myo: Option<MyoReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<ReplayReport>,
    #[serde(default, flatten)]
    pub fault: DeviceFault,
}

/// The features role's results.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct FeaturesResults {
    /// Ticks coded with EMG older than the tick (realtime).
    pub stale_emg_ticks: u64,
}

/// The reward role's results.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct RewardResults {
    /// Presses its rewards carried.
    pub presses: u64,
    /// Its reward source.
    pub source: String,
}

/// The learner's results.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct LearnerResults {
    pub learner_digest: String,
    pub updates: u64,
    pub skipped_updates: u64,
    pub held_for_stale_emg: u64,
}

/// The simulated teacher's results.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TeacherResults {
    pub presses: u64,
}

/// A person's keyboard process's results.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct KeyboardResults {
    pub presses_positive: u64,
    pub presses_negative: u64,
    pub last_tick: Option<u64>,
    /// How the person left: `quit key`, `ctrl-c`, `run ended`, `terminated`, `swapped out`.
    pub exit: String,
    pub frames: u64,
    pub frames_per_second: f64,
}

/// The recorder's results.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct RecordResults {
    pub recording: RecordingReport,
}

/// The recording as the recorder finished it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RecordingReport {
    pub path: String,
    /// Messages written per topic (without the slash).
    pub messages: BTreeMap<String, u64>,
    /// Samples missing from the recording.
    pub dropped: u64,
    /// The recording files of this run, oldest first.
    pub segments: Vec<String>,
}

/// Why a results file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    #[error("{path}: cannot read: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a results file of this build: {source}")]
    Decode { path: PathBuf, source: serde_json::Error },
    #[error("{path}: results schema {found}, this build reads {RESULTS_SCHEMA}")]
    Schema { path: PathBuf, found: u32 },
    #[error("{path}: cannot write: {source}")]
    Write { path: PathBuf, source: std::io::Error },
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
    let path = results_path(dir, role);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(ResultsError::Read { path, source }),
    };
    #[derive(Deserialize)]
    struct Version {
        schema_version: u32,
    }
    match serde_json::from_str::<Version>(&text) {
        Ok(v) if v.schema_version != RESULTS_SCHEMA => {
            return Err(ResultsError::Schema { path, found: v.schema_version });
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
        std::fs::create_dir_all(parent)
            .map_err(|source| ResultsError::Write { path: path.clone(), source })?;
    }
    let json = serde_json::to_string_pretty(report).expect("plain data serializes");
    std::fs::write(&path, json + "\n").map_err(|source| ResultsError::Write { path, source })
}
