//! Lockstep throughput of the whole pipeline (every role in its own process), with and
//! without the recorder, under the `[realtime]` settings of `config/paper.toml` and under the
//! kernel's defaults (SCHED_OTHER, any CPU), measured side by side with the bare ring of
//! [`super::ring`] (under the kernel's defaults, under SCHED_FIFO on any CPU, and under the
//! configured settings), so the pipeline's cost is also given as a ratio to the IPC floor of
//! the same run, and to the floor of IPC plus the in-process learning step.
//!
//! Also the helper every pipeline benchmark runs `acrl run` through: a child process of this
//! executable, whose `summary.json` it reads.

use super::BenchPlan;
use super::ring;
use super::stats::Samples;
use acrl_shared::Config;
use acrl_shared::realtime::{Policy, RealtimeParams, RoleRealtime};
use acrl_shared::services::Role;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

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
pub fn run_acrl(out: &Path, name: &str, args: &[String]) -> Result<(PathBuf, Value), String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the acrl executable: {e}"))?;
    let dir = out.join(name);
    let o = Command::new(exe)
        .args(["run", "--quiet", "--name", name, "--out"])
        .arg(&dir)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cannot start `acrl run` for {name}: {e}"))?;
    if !o.status.success() {
        return Err(format!(
            "{name}: `acrl run` failed ({}): {}",
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    let summary = read_summary(&dir)?;
    Ok((dir, summary))
}

/// A run folder's `summary.json`.
pub fn read_summary(dir: &Path) -> Result<Value, String> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Whether the roles of a run applied its `[realtime]` settings (they then report what they
/// obtained in the summary's `realtime`).
pub fn applied_realtime(summary: &Value) -> bool {
    summary.get("realtime").is_some_and(|v| !v.is_null())
}

fn lockstep(
    out: &Path,
    name: &str,
    steps: u64,
    record: bool,
    extra: &[String],
) -> Result<(f64, bool), String> {
    let mut args: Vec<String> = vec!["--mode".into(), "lockstep".into(), "--steps".into(), steps.to_string()];
    if !record {
        args.push("--no-record".into());
    }
    for set in extra {
        args.extend(["--set".to_string(), set.clone()]);
    }
    let (_, v) = run_acrl(out, name, &args)?;
    let sps = v["steps_per_second"].as_f64().ok_or_else(|| format!("{name}: no steps_per_second"))?;
    Ok((sps, applied_realtime(&v)))
}

/// The figures.
pub struct Throughput {
    with_recorder: Samples,
    without_recorder: Samples,
    kernel_with_recorder: Samples,
    applied: bool,
    ring: Samples,
    ring_p50_ns: Samples,
    ring_fifo: Samples,
    ring_fifo_p50_ns: Samples,
    ring_configured: Samples,
    ring_configured_p50_ns: Samples,
    steps: u64,
    /// The in-process full step, ns, once known: the compute half of the floor.
    step_ns: Option<f64>,
}

/// Runs `repeats` rounds of (the ring under the kernel's defaults, under SCHED_FIFO, under the
/// configured settings; the pipeline with the recorder, without it, with it under the kernel's
/// defaults) in turn, so that slow phases of a shared machine hit all alike.
pub fn run(out: &Path, plan: &BenchPlan) -> Result<Throughput, String> {
    let (repeats, steps) = if plan.quick { (3, 10_000) } else { (7, 40_000) };
    let configured = Config::paper().realtime;
    let fifo = fifo_anywhere();
    let kernel = kernel_overrides();
    let mut v: [Vec<f64>; 9] = Default::default();
    let mut applied = false;
    for i in 0..repeats {
        for (k, params) in [None, Some(&fifo), Some(&configured)].into_iter().enumerate() {
            let r = ring::measure_with(steps, params)?;
            v[2 * k].push(r.rounds_per_second);
            v[2 * k + 1].push(r.p50_ns as f64);
        }
        let (sps, a) = lockstep(out, &format!("bench-rec-{i}"), steps, true, &[])?;
        v[6].push(sps);
        applied = a;
        v[7].push(lockstep(out, &format!("bench-norec-{i}"), steps, false, &[])?.0);
        v[8].push(lockstep(out, &format!("bench-kernel-{i}"), steps, true, &kernel)?.0);
        eprintln!(
            "  round {}/{repeats}: ring {:.0}/s (FIFO {:.0}/s, configured {:.0}/s); pipeline {:.0} steps/s with \
             recorder, {:.0} without, {:.0} under the kernel's defaults",
            i + 1,
            v[0][i],
            v[2][i],
            v[4][i],
            v[6][i],
            v[7][i],
            v[8][i]
        );
    }
    let [ring, ring_p50, ring_fifo, ring_fifo_p50, ring_conf, ring_conf_p50, with, without, kernel] =
        v.map(Samples::new);
    Ok(Throughput {
        with_recorder: with,
        without_recorder: without,
        kernel_with_recorder: kernel,
        applied,
        ring,
        ring_p50_ns: ring_p50,
        ring_fifo,
        ring_fifo_p50_ns: ring_fifo_p50,
        ring_configured: ring_conf,
        ring_configured_p50_ns: ring_conf_p50,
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
        let row = |name: &str, s: &Samples, floor: Option<&Samples>| {
            let vs = floor.map_or(String::new(), |ring| {
                let compute = self
                    .compute_floor(ring)
                    .map_or(String::new(), |f| format!(", IPC+compute {:>5.2}x", f / s.median()));
                format!("   vs its ring {:>5.2}x{compute}", ring.median() / s.median())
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
        t += &row("bare iceoryx2 ring, 3 hops, kernel scheduling", &self.ring, None);
        t += &row(&format!("bare ring, SCHED_FIFO {FIFO_PRIORITY}, any CPU"), &self.ring_fifo, None);
        t += &row("bare ring, the configured [realtime] (IPC floor)", &self.ring_configured, None);
        if let Some(f) = self.compute_floor(&self.ring_configured) {
            t += &format!(
                "  {:<52} {:>15.0}/s (configured ring + in-process full step)\n",
                "IPC + compute floor", f
            );
        }
        let note = if self.applied { "" } else { " (not applied yet)" };
        let conf = Some(&self.ring_configured);
        t += &row(&format!("pipeline with the recorder{note}"), &self.with_recorder, conf);
        t += &row(&format!("pipeline without the recorder{note}"), &self.without_recorder, conf);
        t += &row(
            "pipeline with the recorder, kernel scheduling",
            &self.kernel_with_recorder,
            Some(&self.ring),
        );
        t += &format!(
            "  ring round trip median {:.1} us (SCHED_FIFO any CPU {:.1} us, configured {:.1} us)\n",
            self.ring_p50_ns.median() / 1e3,
            self.ring_fifo_p50_ns.median() / 1e3,
            self.ring_configured_p50_ns.median() / 1e3
        );
        t
    }

    /// The figures as JSON.
    pub fn to_json(&self) -> Value {
        let ring = self.ring_configured.median();
        let kernel_ring = self.ring.median();
        let floor = self.compute_floor(&self.ring_configured);
        json!({
            "steps": self.steps,
            "ring_rounds_per_second": self.ring.to_json(),
            "ring_round_trip_p50_ns": self.ring_p50_ns.to_json(),
            "ring_fifo_rounds_per_second": self.ring_fifo.to_json(),
            "ring_fifo_round_trip_p50_ns": self.ring_fifo_p50_ns.to_json(),
            "ring_configured_rounds_per_second": self.ring_configured.to_json(),
            "ring_configured_round_trip_p50_ns": self.ring_configured_p50_ns.to_json(),
            "ipc_compute_floor_steps_per_second": floor,
            "ratios_note": "cost_ratio_*: the ring scheduled as the run (configured, or kernel) over the run; floor_ratio_*: configured ring + in-process step over the run",
            "realtime_applied_by_the_roles": self.applied,
            "with_recorder_steps_per_second": self.with_recorder.to_json(),
            "without_recorder_steps_per_second": self.without_recorder.to_json(),
            "kernel_scheduling_with_recorder_steps_per_second": self.kernel_with_recorder.to_json(),
            "cost_ratio_with_recorder": ring / self.with_recorder.median(),
            "cost_ratio_without_recorder": ring / self.without_recorder.median(),
            "cost_ratio_kernel_scheduling_with_recorder": kernel_ring / self.kernel_with_recorder.median(),
            "floor_ratio_with_recorder": floor.map(|f| f / self.with_recorder.median()),
            "floor_ratio_without_recorder": floor.map(|f| f / self.without_recorder.median()),
        })
    }
}
