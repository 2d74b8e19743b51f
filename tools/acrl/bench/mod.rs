//! `acrl bench`: benchmarks that print their figures and write them to `bench.json`: medians
//! with their spread, latencies as p50, p99, p99.9, max and misses, each beside the floor
//! measured in the same run (the bare iceoryx2 ring for throughput, a timer loop for wake-up
//! latency). Into the output folder go `bench.json`, the histograms of every realtime run and
//! timer loop (`latency/`, each as `.hgrm` and `.hlog`), and their percentile-distribution plots.
//!
//! - [`inprocess`]: one full learning step, tile coding, the learner update (no IPC), and
//!   [`credit`], the learner step of every way of crediting the presses against the paper's;
//! - [`pipeline`]: lockstep throughput, with and without the recorder, against the ring;
//! - [`realtime`]: sense-to-act at 33 Hz and 1 kHz, idle and under [`load`], against [`floor`];
//! - [`memory`]: every role's resident memory over a long lockstep run;
//! - [`joints`]: the in-process step and lockstep throughput for 1, 2, 4 and 6 joints.

pub mod credit;
pub mod floor;
pub mod inprocess;
pub mod joints;
pub mod json;
pub mod load;
pub mod memory;
pub mod pipeline;
pub mod realtime;
pub mod ring;
pub mod stats;

use crate::pipeline::results::ResultsError;
use acrl_shared::Config;
use acrl_shared::services::Role;
use joints::JointsError;
use json::{BENCH_SCHEMA, BenchJson, Machine};
use pipeline::PipelineError;
use realtime::RealtimeError;
use std::path::{Path, PathBuf};

/// Why `acrl bench` stopped: a part it was asked for that does not exist, or one that failed.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// An `--only` name that is no part.
    #[error("unknown bench part '{name}' (expected {})", Parts::NAMES.join(", "))]
    UnknownPart { name: String },
    /// An `--only` that names no part, which would run nothing.
    #[error("--only needs at least one of {}", Parts::NAMES.join(", "))]
    NoPart,
    /// The output folder could not be created.
    #[error("{path}: cannot create: {source}")]
    CreateDir { path: PathBuf, source: std::io::Error },
    /// The lockstep or the memory part failed.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    /// The realtime part failed.
    #[error(transparent)]
    Realtime(#[from] RealtimeError),
    /// The joints part failed.
    #[error(transparent)]
    Joints(#[from] JointsError),
    /// `bench.json` could not be written.
    #[error(transparent)]
    Write(#[from] ResultsError),
}

/// What to measure, as the command line gives it today.
pub struct BenchPlan {
    /// Fewer repetitions, for a quick look.
    pub quick: bool,
}

/// Every choice `acrl bench` offers.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BenchOptions {
    /// Fewer repetitions and short realtime runs (33 Hz x 300, 1 kHz x 5000), under ~3 minutes.
    pub quick: bool,
    /// The goals' full lengths: 33 Hz x 40,000 ticks (20 minutes each, idle and loaded) and
    /// 1 kHz x 100,000. Without it 33 Hz runs 2,000 ticks.
    pub full: bool,
    /// The parts to run; all of them by default.
    pub parts: Parts,
}

/// The parts of `acrl bench`, each of which can be run on its own (`--only`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Parts {
    /// [`inprocess`].
    pub inprocess: bool,
    /// [`pipeline`] (and the ring).
    pub lockstep: bool,
    /// [`realtime`] (and the timer floor).
    pub realtime: bool,
    /// [`memory`].
    pub memory: bool,
    /// [`joints`].
    pub joints: bool,
}

impl Default for Parts {
    fn default() -> Self {
        Self { inprocess: true, lockstep: true, realtime: true, memory: true, joints: true }
    }
}

impl Parts {
    /// No part.
    const NONE: Self =
        Self { inprocess: false, lockstep: false, realtime: false, memory: false, joints: false };

    /// The names `--only` takes.
    pub const NAMES: [&str; 5] = ["inprocess", "lockstep", "realtime", "memory", "joints"];

    /// Parses a comma-separated list of [`Parts::NAMES`].
    pub fn parse(list: &str) -> Result<Self, BenchError> {
        let mut parts = Self::NONE;
        for name in list.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            let flag = match name {
                "inprocess" => &mut parts.inprocess,
                "lockstep" => &mut parts.lockstep,
                "realtime" => &mut parts.realtime,
                "memory" => &mut parts.memory,
                "joints" => &mut parts.joints,
                other => return Err(BenchError::UnknownPart { name: other.to_string() }),
            };
            *flag = true;
        }
        if parts == Self::NONE {
            return Err(BenchError::NoPart);
        }
        Ok(parts)
    }

    /// The names of the parts that run.
    pub fn names(&self) -> Vec<&'static str> {
        let on = [self.inprocess, self.lockstep, self.realtime, self.memory, self.joints];
        Self::NAMES.into_iter().zip(on).filter(|(_, on)| *on).map(|(n, _)| n).collect()
    }
}

/// Runs every benchmark of `plan` (see [`run_with`]).
pub fn run(out: &Path, plan: &BenchPlan) -> Result<(), BenchError> {
    run_with(out, &BenchOptions { quick: plan.quick, full: false, parts: Parts::default() })
}

/// Runs every benchmark, prints the tables, writes `bench.json`, the histograms (`.hgrm` and
/// `.hlog`) and the plots into `out`.
pub fn run_with(out: &Path, opts: &BenchOptions) -> Result<(), BenchError> {
    std::fs::create_dir_all(out)
        .map_err(|source| BenchError::CreateDir { path: out.to_path_buf(), source })?;
    let plan = BenchPlan { quick: opts.quick };
    let started = std::time::Instant::now();
    let mode = if opts.full {
        "full"
    } else if opts.quick {
        "quick"
    } else {
        "default"
    };
    let mut report = BenchJson {
        schema_version: BENCH_SCHEMA,
        mode: mode.to_string(),
        machine: Machine::this(),
        parts: opts.parts.names().into_iter().map(String::from).collect(),
        inprocess: None,
        lockstep: None,
        realtime: None,
        memory: None,
        joints: None,
        seconds: 0.0,
    };

    let parts = opts.parts;
    let mut step_ns = None;
    if parts.inprocess {
        eprintln!("in-process learning step (no IPC) ...");
        let inproc = inprocess::run(&plan);
        println!("{}", inproc.table());
        report.inprocess = Some(inproc.report());
        step_ns = Some(inproc.full_step_ns());
    }

    if parts.lockstep {
        eprintln!("lockstep pipeline throughput and the bare iceoryx2 ring ...");
        let mut tp = pipeline::run(out, &plan)?;
        if let Some(ns) = step_ns {
            tp = tp.with_step_floor(ns);
        }
        println!("{}", tp.table());
        report.lockstep = Some(tp.report());
    }

    let mut written = Vec::new();
    if parts.realtime {
        eprintln!("realtime pipeline latency and the timer floor ...");
        let arm = Config::paper().realtime.for_role(Role::Arm);
        let rt = realtime::run(out, opts, &arm)?;
        println!("{}", rt.table());
        report.realtime = Some(rt.report());
        written = rt.written;
    }

    if parts.memory {
        eprintln!("resident memory of every role over a long lockstep run ...");
        let mem = memory::run(out, opts)?;
        println!("{}", mem.table());
        report.memory = Some(mem.report());
    }

    if parts.joints {
        eprintln!("the cost of a tick for 1, 2, 4 and 6 joints ...");
        let j = joints::run(out, &plan)?;
        println!("{}", j.table());
        report.joints = Some(j.report());
    }

    report.seconds = started.elapsed().as_secs_f64();
    let path = out.join("bench.json");
    crate::pipeline::results::write_json(&path, &report)?;
    for p in &written {
        eprintln!("wrote {}", p.display());
    }
    eprintln!("wrote {}", path.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::Parts;

    #[test]
    fn only_takes_a_list_of_known_parts() {
        let p = Parts::parse("lockstep, inprocess").unwrap();
        assert_eq!(p.names(), ["inprocess", "lockstep"]);
        assert_eq!(Parts::default().names(), Parts::NAMES);
        let e = Parts::parse("inprocess,latency").unwrap_err().to_string();
        assert!(e.contains("'latency'") && e.contains("realtime"), "{e}");
        assert!(Parts::parse(" , ").unwrap_err().to_string().contains("at least one"));
    }
}
