//! Resident memory of every role over a long lockstep run (every role and the recorder): it
//! must stay constant after warm-up, as nothing in the loop keeps samples. Each role's own
//! figures (`rss_kib` in `results/<role>.json`: sampled after tick
//! [`acrl_shared::process::WARM_TICK`] and at its end) are used where the role reports them;
//! otherwise this benchmark samples the role's `/proc/<pid>/status` from outside while the run
//! goes, and says so.

use super::BenchOptions;
use super::pipeline::PipelineError;
use crate::pipeline::ipc;
use crate::pipeline::results::read_report;
use acrl_shared::process::{RssProbe, field_kib};
use acrl_shared::services::Role;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How often the outside sampler reads the roles' memory.
const SAMPLE_EVERY: Duration = Duration::from_millis(100);
/// How long after a role appears its outside "warm" sample is taken: start-up is over and the
/// lockstep loop has done thousands of ticks.
const WARM_AFTER: Duration = Duration::from_secs(2);
/// Growth above this fraction after warm-up fails the memory goal.
pub const GOAL_GROWTH: f64 = 0.01;

/// One role's resident memory after warm-up and at the end.
#[derive(Debug, Clone, PartialEq)]
pub struct RoleMemory {
    /// The role.
    pub role: String,
    /// After warm-up, KiB.
    pub warm_kib: Option<u64>,
    /// At the end, KiB.
    pub end_kib: Option<u64>,
    /// Where the figures come from.
    pub source: MemorySource,
}

/// Where a role's memory figures come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MemorySource {
    /// Its own results (`rss_kib`).
    Role,
    /// Read from outside, from `/proc/<pid>/status`.
    Sampled,
}

impl RoleMemory {
    /// Growth from warm-up to the end, as a fraction.
    pub fn growth(&self) -> Option<f64> {
        Some(self.end_kib? as f64 / self.warm_kib?.max(1) as f64 - 1.0)
    }
}

/// The memory figures.
pub struct Memory {
    /// Lockstep steps of the run.
    pub steps: u64,
    /// Per role.
    pub roles: Vec<RoleMemory>,
}

/// What the outside sampler saw of one process.
#[derive(Default)]
struct Samples {
    first_seen: Option<Instant>,
    warm: Option<u64>,
    /// The last sample before the role wrote its results: a role that is done lingers, and one
    /// that is being stopped unmaps its shared memory, which would read as a shrink.
    end: Option<u64>,
}

/// Runs the lockstep pipeline for 1M steps (100k with `quick`) and collects every role's
/// memory figures.
pub fn run(out: &Path, opts: &BenchOptions) -> Result<Memory, PipelineError> {
    let steps: u64 = if opts.quick { 100_000 } else { 1_000_000 };
    let name = "bench-memory";
    let dir = out.join(name);
    let exe = std::env::current_exe().map_err(PipelineError::Exe)?;
    let mut child = Command::new(exe)
        .args([
            "run",
            "--quiet",
            "--mode",
            "lockstep",
            "--name",
            name,
            "--steps",
            &steps.to_string(),
            "--out",
        ])
        .arg(&dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|source| PipelineError::Start { name: name.to_string(), source })?;
    let prefix = format!("acrl/{name}/");
    let mut pids: BTreeMap<String, u32> = BTreeMap::new();
    let mut seen: BTreeMap<String, Samples> = BTreeMap::new();
    let status = loop {
        if let Some(status) =
            child.try_wait().map_err(|source| PipelineError::Wait { name: name.to_string(), source })?
        {
            break status;
        }
        if pids.len() < Role::ALL.len() {
            // The supervisor is a node of the run too; only the roles count.
            for (node, pid) in ipc::live_nodes(&prefix) {
                if let Some(role) = node.strip_prefix(&prefix).and_then(Role::from_name) {
                    pids.insert(role.name().to_string(), pid);
                }
            }
        }
        let now = Instant::now();
        for (role, pid) in &pids {
            if dir.join("results").join(format!("{role}.json")).exists() {
                continue;
            }
            let Some(kib) = std::fs::read_to_string(format!("/proc/{pid}/status"))
                .ok()
                .and_then(|s| field_kib(&s, "VmRSS"))
            else {
                continue;
            };
            let s = seen.entry(role.clone()).or_default();
            let first = *s.first_seen.get_or_insert(now);
            if s.warm.is_none() && now - first >= WARM_AFTER {
                s.warm = Some(kib);
            }
            s.end = Some(kib);
        }
        std::thread::sleep(SAMPLE_EVERY);
    };
    if !status.success() {
        let mut err = String::new();
        if let Some(mut e) = child.stderr.take() {
            let _ = std::io::Read::read_to_string(&mut e, &mut err);
        }
        return Err(PipelineError::Failed { name: name.to_string(), status, stderr: err.trim().to_string() });
    }
    // The recording of a long run is large and not needed here.
    for segment in crate::record::segments(&dir) {
        let _ = std::fs::remove_file(segment);
    }

    let mut roles = Vec::new();
    for role in Role::ALL {
        let own = read_probe(&dir, role)?;
        let sampled = seen.get(role.name());
        let m = match own {
            Some(p) => RoleMemory {
                role: role.name().into(),
                warm_kib: p.warm,
                end_kib: p.end,
                source: MemorySource::Role,
            },
            None => RoleMemory {
                role: role.name().into(),
                warm_kib: sampled.and_then(|s| s.warm),
                end_kib: sampled.and_then(|s| s.end),
                source: MemorySource::Sampled,
            },
        };
        roles.push(m);
    }
    Ok(Memory { steps, roles })
}

/// A role's own `rss_kib` figures from `results/<role>.json`, if it reports them.
fn read_probe(dir: &Path, role: Role) -> Result<Option<RssProbe>, PipelineError> {
    let report = read_report::<()>(dir, role.name())?;
    Ok(report.and_then(|r| r.rss_kib))
}

impl Memory {
    /// The figures as a table.
    pub fn table(&self) -> String {
        let mut t = format!(
            "Resident memory over a {}-step lockstep run, every role and the recorder (after warm-up -> end; goal: < {}% growth):\n",
            self.steps,
            GOAL_GROWTH * 100.0
        );
        for r in &self.roles {
            let kib = |v: Option<u64>| v.map_or_else(|| "-".to_string(), |v| format!("{v} KiB"));
            let growth = r.growth().map_or_else(|| "-".to_string(), |g| format!("{:+.2}%", g * 100.0));
            let how = if r.source == MemorySource::Role {
                "reported by the role (after its warm-up tick, at its end)"
            } else {
                "sampled from outside (/proc/<pid>/status: 2 s after start, last before its results)"
            };
            t += &format!(
                "  {:<9} {:>12} -> {:>12}   {:>8}   {how}\n",
                r.role,
                kib(r.warm_kib),
                kib(r.end_kib),
                growth
            );
        }
        t
    }

    /// The figures for `bench.json` (KiB).
    pub fn report(&self) -> MemoryReport {
        let roles = self
            .roles
            .iter()
            .map(|r| RoleMemoryReport {
                role: r.role.clone(),
                warm_kib: r.warm_kib,
                end_kib: r.end_kib,
                growth: r.growth(),
                source: r.source,
            })
            .collect();
        MemoryReport { steps: self.steps, goal_growth: GOAL_GROWTH, roles }
    }
}

/// The memory figures in `bench.json` (KiB).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MemoryReport {
    pub steps: u64,
    /// [`GOAL_GROWTH`].
    pub goal_growth: f64,
    pub roles: Vec<RoleMemoryReport>,
}

/// One role's resident memory in `bench.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoleMemoryReport {
    pub role: String,
    pub warm_kib: Option<u64>,
    pub end_kib: Option<u64>,
    /// From warm-up to the end, as a fraction.
    pub growth: Option<f64>,
    pub source: MemorySource,
}
