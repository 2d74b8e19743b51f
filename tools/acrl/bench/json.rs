//! The layout of `bench.json`: the machine, the parts that ran and each part's figures.

use super::inprocess::InProcessReport;
use super::joints::JointsReport;
use super::memory::MemoryReport;
use super::pipeline::LockstepReport;
use super::realtime::RealtimeReport;
use serde::{Deserialize, Serialize};

/// The version of `bench.json`'s layout.
pub const BENCH_SCHEMA: u32 = 1;

/// Everything one `acrl bench` measured. A part that did not run is left out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchJson {
    /// [`BENCH_SCHEMA`].
    pub schema_version: u32,
    /// `quick`, `default` or `full`.
    pub mode: String,
    pub machine: Machine,
    /// The parts that ran ([`super::Parts::NAMES`]).
    pub parts: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inprocess: Option<InProcessReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lockstep: Option<LockstepReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realtime: Option<RealtimeReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub memory: Option<MemoryReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joints: Option<JointsReport>,
    /// How long the whole bench took.
    pub seconds: f64,
}

/// The machine the figures come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// CPUs this process may use.
    pub cpus: usize,
    /// The CPU model (`/proc/cpuinfo`), empty if unknown.
    pub model: String,
    /// The kernel release, empty if unknown.
    pub kernel: String,
}

impl Machine {
    /// This machine.
    pub fn this() -> Self {
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| s.lines().find(|l| l.starts_with("model name")).map(|l| l.to_string()))
            .and_then(|l| l.split_once(':').map(|(_, m)| m.trim().to_string()))
            .unwrap_or_default();
        let kernel =
            std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default().trim().to_string();
        Self { cpus, model, kernel }
    }
}
