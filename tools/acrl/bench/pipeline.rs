//! Lockstep throughput of the whole pipeline (every role in its own process), with and
//! without the recorder, under the `[realtime]` settings of `config/paper.toml` and under the
//! kernel's defaults (SCHED_OTHER, any CPU), measured side by side with the bare ring of
//! [`super::ring`] along the tick's path (under the kernel's defaults, under SCHED_FIFO on any
//! CPU, and under the configured settings) and along its longest path (configured), so the
//! pipeline's cost is also given as a ratio to the IPC floor of the same run, and to the floor
//! of IPC plus the in-process learning step.
//!
//! Also the helper every pipeline benchmark runs `acrl run` through: a child process of this
//! executable, whose `summary.json` it reads.

use super::BenchPlan;
use super::ring::{self, RingError};
use super::stats::{SampleStats, Samples};
use crate::pipeline::results::ResultsError;
use crate::pipeline::summary::{self, RunSummary};
use acrl_shared::Config;
use acrl_shared::realtime::{Policy, RealtimeParams, RoleRealtime};
use acrl_shared::services::Role;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};

/// Why a pipeline benchmark failed: its `acrl run`, what the run wrote, or the ring beside it.
/// Each names the run or the file.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// This executable, which the benchmark runs as `acrl run`, cannot be found.
    #[error("cannot find the acrl executable: {0}")]
    Exe(#[source] std::io::Error),
    /// The run's process could not be started.
    #[error("cannot start `acrl run` for {name}: {source}")]
    Start { name: String, source: std::io::Error },
    /// The run's process could not be waited for.
    #[error("{name}: {source}")]
    Wait { name: String, source: std::io::Error },
    /// The run failed; its own error output says why.
    #[error("{name}: `acrl run` failed ({status}): {stderr}")]
    Failed { name: String, status: ExitStatus, stderr: String },
    /// The run's `summary.json` or a role's results could not be read.
    #[error(transparent)]
    Results(#[from] ResultsError),
    /// The run ended without writing its `summary.json`.
    #[error("{path}: the run wrote no summary")]
    NoSummary { path: PathBuf },
    /// The summary has no throughput, as the arm reported none.
    #[error("{path}: no steps_per_second (the arm reported none)")]
    NoThroughput { path: PathBuf },
    /// The bare ring measured beside the pipeline failed.
    #[error(transparent)]
    Ring(#[from] RingError),
}

/// The priority of the SCHED_FIFO variants: the middle of the range, as `chrt -f 50`.
pub const FIFO_PRIORITY: i32 = 50;

/// The `--set` overrides that give every role the kernel's defaults: SCHED_OTHER at nice 0,
/// any CPU, nothing locked or pre-faulted, no wake-up latency request.
pub fn kernel_overrides() -> Vec<String> {
    let mut v = Vec::new();
    for section in std::iter::once("default").chain(Role::ALL.map(Role::name)) {
        for kv in [
            "policy=\"other\"",
            "priority=0",
            "cpus=[]",
            "mlockall=false",
            "prefault=false",
            "wakeup_latency_us=\"kernel\"",
        ] {
            v.push(format!("realtime.{section}.{kv}"));
        }
    }
    v
}

/// Every role under SCHED_FIFO at [`FIFO_PRIORITY`] on any CPU, for the ring's comparison.
pub fn fifo_anywhere() -> RealtimeParams {
    let fifo = RoleRealtime { policy: Policy::Fifo, priority: FIFO_PRIORITY, ..RoleRealtime::default() };
    RealtimeParams { default: fifo, ..RealtimeParams::default() }
}

/// Runs `acrl run --quiet --name NAME --out OUT/NAME ARGS...` and returns the run folder and
/// its summary. The error carries the run's own error output.
pub fn run_acrl(out: &Path, name: &str, args: &[String]) -> Result<(PathBuf, RunSummary), PipelineError> {
    let exe = std::env::current_exe().map_err(PipelineError::Exe)?;
    let dir = out.join(name);
    let o = Command::new(exe)
        // Fresh: a folder left by an earlier bench holds a finished run, which would resume.
        .args(["run", "--quiet", "--fresh", "--name", name, "--out"])
        .arg(&dir)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .map_err(|source| PipelineError::Start { name: name.to_string(), source })?;
    if !o.status.success() {
        return Err(PipelineError::Failed {
            name: name.to_string(),
            status: o.status,
            stderr: String::from_utf8_lossy(&o.stderr).trim().to_string(),
        });
    }
    let summary = read_summary(&dir)?;
    Ok((dir, summary))
}

/// A run folder's `summary.json`.
pub fn read_summary(dir: &Path) -> Result<RunSummary, PipelineError> {
    summary::read(dir)?.ok_or_else(|| PipelineError::NoSummary { path: summary::summary_path(dir) })
}

/// Whether the roles of a run applied its `[realtime]` settings (they then report what they
/// obtained in the summary's `realtime`).
pub fn applied_realtime(summary: &RunSummary) -> bool {
    !summary.realtime.is_empty()
}

fn lockstep(
    out: &Path,
    name: &str,
    steps: u64,
    record: bool,
    extra: &[String],
) -> Result<(f64, bool), PipelineError> {
    let mut args: Vec<String> = vec!["--mode".into(), "lockstep".into(), "--steps".into(), steps.to_string()];
    if !record {
        args.push("--no-record".into());
    }
    for set in extra {
        args.extend(["--set".to_string(), set.clone()]);
    }
    let (dir, s) = run_acrl(out, name, &args)?;
    let sps = s
        .steps_per_second
        .ok_or_else(|| PipelineError::NoThroughput { path: summary::summary_path(&dir) })?;
    Ok((sps, applied_realtime(&s)))
}

/// The figures.
pub struct Throughput {
    with_recorder: Samples,
    without_recorder: Samples,
    kernel_with_recorder: Samples,
    applied: bool,
    /// The tick's path ([`ring::Path::Tick`]) under the kernel's defaults.
    ring: RingSamples,
    /// The tick's path under SCHED_FIFO on any CPU.
    ring_fifo: RingSamples,
    /// The tick's path under the configured settings: the pipeline's IPC floor.
    ring_configured: RingSamples,
    /// The longest path ([`ring::Path::Longest`]) under the configured settings.
    ring_longest: RingSamples,
    steps: u64,
    /// The in-process full step, ns, once known: the compute half of the floor.
    step_ns: Option<f64>,
}

/// One ring's round trips per second and median round trip (ns), run after run.
#[derive(Default)]
struct RingSamples {
    rounds_per_second: Vec<f64>,
    p50_ns: Vec<f64>,
}

impl RingSamples {
    fn push(&mut self, r: ring::RingFigures) -> f64 {
        self.rounds_per_second.push(r.rounds_per_second);
        self.p50_ns.push(r.p50_ns as f64);
        r.rounds_per_second
    }

    fn rate(&self) -> Samples {
        Samples::new(self.rounds_per_second.clone())
    }

    fn p50(&self) -> Samples {
        Samples::new(self.p50_ns.clone())
    }
}

/// Runs `repeats` rounds of (the rings under the kernel's defaults, under SCHED_FIFO, under the
/// configured settings; the pipeline with the recorder, without it, with it under the kernel's
/// defaults) in turn, so that slow phases of a shared machine hit all alike.
pub fn run(out: &Path, plan: &BenchPlan) -> Result<Throughput, PipelineError> {
    let (repeats, steps) = if plan.quick { (3, 10_000) } else { (7, 40_000) };
    let configured = Config::paper().realtime;
    let fifo = fifo_anywhere();
    let kernel = kernel_overrides();
    let (mut ring, mut ring_fifo, mut ring_conf, mut ring_longest) = Default::default();
    let (mut with, mut without, mut kernel_with) = (Vec::new(), Vec::new(), Vec::new());
    let mut applied = false;
    for i in 0..repeats {
        let tick = ring::Path::Tick;
        let r0 = RingSamples::push(&mut ring, ring::measure_with(tick, steps, None)?);
        let r1 = RingSamples::push(&mut ring_fifo, ring::measure_with(tick, steps, Some(&fifo))?);
        let r2 = RingSamples::push(&mut ring_conf, ring::measure_with(tick, steps, Some(&configured))?);
        let longest = ring::measure_with(ring::Path::Longest, steps, Some(&configured))?;
        let r3 = RingSamples::push(&mut ring_longest, longest);
        let (sps, a) = lockstep(out, &format!("bench-rec-{i}"), steps, true, &[])?;
        with.push(sps);
        applied = a;
        without.push(lockstep(out, &format!("bench-norec-{i}"), steps, false, &[])?.0);
        kernel_with.push(lockstep(out, &format!("bench-kernel-{i}"), steps, true, &kernel)?.0);
        eprintln!(
            "  round {}/{repeats}: 4-hop ring {r0:.0}/s (FIFO {r1:.0}/s, configured {r2:.0}/s; 3 hops configured \
             {r3:.0}/s); pipeline {sps:.0} steps/s with recorder, {:.0} without, {:.0} under the kernel's defaults",
            i + 1,
            without[i],
            kernel_with[i]
        );
    }
    Ok(Throughput {
        with_recorder: Samples::new(with),
        without_recorder: Samples::new(without),
        kernel_with_recorder: Samples::new(kernel_with),
        applied,
        ring,
        ring_fifo,
        ring_configured: ring_conf,
        ring_longest,
        steps,
        step_ns: None,
    })
}

impl Throughput {
    /// Adds the in-process full step (ns) as the compute half of the floor.
    pub fn with_step_floor(mut self, step_ns: f64) -> Self {
        self.step_ns = Some(step_ns);
        self
    }

    /// Steps per second of a loop that only passed the sample around `ring` and computed one
    /// in-process step: the best a lockstep pipeline scheduled like that ring could do here.
    fn compute_floor(&self, ring: &Samples) -> Option<f64> {
        let ring_ns = 1e9 / ring.median();
        self.step_ns.map(|s| 1e9 / (ring_ns + s))
    }

    /// The figures as a table. Each pipeline is compared with the ring scheduled as it is: the
    /// configured `[realtime]` runs with the configured ring, the kernel-scheduled run with the
    /// kernel-scheduled ring.
    pub fn table(&self) -> String {
        let conf = self.ring_configured.rate();
        let longest = self.ring_longest.rate();
        let row = |name: &str, s: &Samples, floor: Option<&Samples>, also: Option<&Samples>| {
            let vs = floor.map_or(String::new(), |ring| {
                let compute = self
                    .compute_floor(ring)
                    .map_or(String::new(), |f| format!(", IPC+compute {:>5.2}x", f / s.median()));
                let three =
                    also.map_or(String::new(), |r| format!(", 3 hops {:>5.2}x", r.median() / s.median()));
                format!("   vs its ring {:>5.2}x{compute}{three}", ring.median() / s.median())
            });
            format!(
                "  {name:<52} median {:>8.0}/s   min {:>8.0}   max {:>8.0}{vs}\n",
                s.median(),
                s.quantile(0.0),
                s.quantile(1.0)
            )
        };
        let mut t = format!(
            "Lockstep throughput ({} steps per run, all roles in their own processes; ratios: how many times slower):\n",
            self.steps
        );
        t += &row("bare iceoryx2 ring, 4 hops, kernel scheduling", &self.ring.rate(), None, None);
        t += &row(
            &format!("bare ring, 4 hops, SCHED_FIFO {FIFO_PRIORITY}, any CPU"),
            &self.ring_fifo.rate(),
            None,
            None,
        );
        t += &row("bare ring, 4 hops, configured [realtime] (IPC floor)", &conf, None, None);
        t += &row("bare ring, 3 hops (no reward), configured", &longest, None, None);
        if let Some(f) = self.compute_floor(&conf) {
            t += &format!(
                "  {:<52} {:>15.0}/s (configured 4-hop ring + in-process full step)\n",
                "IPC + compute floor", f
            );
        }
        let note = if self.applied { "" } else { " (not applied yet)" };
        t += &row(
            &format!("pipeline with the recorder{note}"),
            &self.with_recorder,
            Some(&conf),
            Some(&longest),
        );
        t += &row(
            &format!("pipeline without the recorder{note}"),
            &self.without_recorder,
            Some(&conf),
            Some(&longest),
        );
        t += &row(
            "pipeline with the recorder, kernel scheduling",
            &self.kernel_with_recorder,
            Some(&self.ring.rate()),
            None,
        );
        t += &format!(
            "  4-hop ring round trip median {:.1} us (SCHED_FIFO any CPU {:.1} us, configured {:.1} us; 3 hops configured {:.1} us)\n",
            self.ring.p50().median() / 1e3,
            self.ring_fifo.p50().median() / 1e3,
            self.ring_configured.p50().median() / 1e3,
            self.ring_longest.p50().median() / 1e3
        );
        t
    }

    /// The figures for `bench.json`.
    pub fn report(&self) -> LockstepReport {
        let ring = self.ring_configured.rate().median();
        let longest = self.ring_longest.rate().median();
        let kernel_ring = self.ring.rate().median();
        let floor = self.compute_floor(&self.ring_configured.rate());
        let with = self.with_recorder.median();
        let without = self.without_recorder.median();
        LockstepReport {
            steps: self.steps,
            ring_hops: ring::Path::Tick.hops(),
            ring_rounds_per_second: self.ring.rate().stats(),
            ring_round_trip_p50_ns: self.ring.p50().stats(),
            ring_fifo_rounds_per_second: self.ring_fifo.rate().stats(),
            ring_fifo_round_trip_p50_ns: self.ring_fifo.p50().stats(),
            ring_configured_rounds_per_second: self.ring_configured.rate().stats(),
            ring_configured_round_trip_p50_ns: self.ring_configured.p50().stats(),
            ring_3_hops_configured_rounds_per_second: self.ring_longest.rate().stats(),
            ring_3_hops_configured_round_trip_p50_ns: self.ring_longest.p50().stats(),
            ipc_compute_floor_steps_per_second: floor,
            ratios_note: RATIOS_NOTE.to_string(),
            realtime_applied_by_the_roles: self.applied,
            with_recorder_steps_per_second: self.with_recorder.stats(),
            without_recorder_steps_per_second: self.without_recorder.stats(),
            kernel_scheduling_with_recorder_steps_per_second: self.kernel_with_recorder.stats(),
            cost_ratio_with_recorder: ring / with,
            cost_ratio_without_recorder: ring / without,
            cost_ratio_kernel_scheduling_with_recorder: kernel_ring / self.kernel_with_recorder.median(),
            cost_ratio_3_hops_with_recorder: longest / with,
            cost_ratio_3_hops_without_recorder: longest / without,
            floor_ratio_with_recorder: floor.map(|f| f / with),
            floor_ratio_without_recorder: floor.map(|f| f / without),
        }
    }
}

/// What the ratios of [`LockstepReport`] compare, as `bench.json` says it.
const RATIOS_NOTE: &str = "cost_ratio_*: the 4-hop ring (arm, features, reward, learner) scheduled as the run \
    (configured, or kernel) over the run; cost_ratio_3_hops_*: the configured 3-hop ring (no reward) over the run; \
    floor_ratio_*: configured 4-hop ring + in-process step over the run";

/// The lockstep figures in `bench.json`: rates per second, round trips in ns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LockstepReport {
    pub steps: u64,
    pub ring_hops: usize,
    pub ring_rounds_per_second: SampleStats,
    pub ring_round_trip_p50_ns: SampleStats,
    pub ring_fifo_rounds_per_second: SampleStats,
    pub ring_fifo_round_trip_p50_ns: SampleStats,
    pub ring_configured_rounds_per_second: SampleStats,
    pub ring_configured_round_trip_p50_ns: SampleStats,
    pub ring_3_hops_configured_rounds_per_second: SampleStats,
    pub ring_3_hops_configured_round_trip_p50_ns: SampleStats,
    /// Null until the in-process step was measured in the same bench.
    pub ipc_compute_floor_steps_per_second: Option<f64>,
    pub ratios_note: String,
    pub realtime_applied_by_the_roles: bool,
    pub with_recorder_steps_per_second: SampleStats,
    pub without_recorder_steps_per_second: SampleStats,
    pub kernel_scheduling_with_recorder_steps_per_second: SampleStats,
    pub cost_ratio_with_recorder: f64,
    pub cost_ratio_without_recorder: f64,
    pub cost_ratio_kernel_scheduling_with_recorder: f64,
    pub cost_ratio_3_hops_with_recorder: f64,
    pub cost_ratio_3_hops_without_recorder: f64,
    pub floor_ratio_with_recorder: Option<f64>,
    pub floor_ratio_without_recorder: Option<f64>,
}
