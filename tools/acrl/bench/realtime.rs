//! Realtime sense-to-act latency of the whole pipeline (every role and the recorder in their
//! own processes, `acrl run --mode realtime`), at 33 Hz (the paper's rate, its 30 ms deadline)
//! and at 1 kHz (a 1 ms deadline), each idle and under a CPU load on every core, under the
//! configured `[realtime]` settings and (1 kHz) under the kernel's scheduling. Beside each run,
//! in this process, a timer loop at the same rate, on the arm's CPUs at SCHED_FIFO 99 (as
//! `cyclictest -p 99`), measures the machine's own wake-up latency over the same seconds: the
//! floor the pipeline's misses are compared with. A separate set of timer loops, alone, shows
//! what SCHED_FIFO does to the wake-ups of this machine, idle and loaded.

use super::BenchOptions;
use super::floor::{self, FloorError, FloorFigures};
use super::load::Load;
use super::pipeline::{PipelineError, applied_realtime, run_acrl};
use super::stats::human_ns;
use crate::pipeline::rt::RtObtained;
use crate::pipeline::summary::summary_path;
use crate::report::ReportError;
use crate::report::curve_as;
use crate::report::hgrm::{Hgrm, HgrmError};
use crate::report::plots::{self, Curve, Level};
use acrl_shared::latency::{Interval, LatencySummary, WriteError};
use acrl_shared::realtime::{Policy, RoleRealtime, WakeupLatency};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// Why the realtime part could not measure a case, or keep or draw what it measured.
#[derive(Debug, thiserror::Error)]
pub enum RealtimeError {
    /// The folder of the histograms could not be created.
    #[error("{path}: cannot create: {source}")]
    CreateDir { path: PathBuf, source: std::io::Error },
    /// A timer loop could not run.
    #[error(transparent)]
    Floor(#[from] FloorError),
    /// A pipeline run failed.
    #[error(transparent)]
    Run(#[from] PipelineError),
    /// A run's summary has no sense-to-act latency, which the part is about.
    #[error("{path}: no latency_ns.sense_to_act")]
    NoSenseToAct { path: PathBuf },
    /// A timer loop's histogram could not be written.
    #[error(transparent)]
    Histogram(#[from] WriteError),
    /// A run's sense-to-act histogram could not be copied out of its run folder.
    #[error("{from} to {to}: {source}")]
    Copy { from: PathBuf, to: PathBuf, source: std::io::Error },
    /// A timer loop's histogram could not be read as a distribution.
    #[error(transparent)]
    Distribution(#[from] HgrmError),
    /// A percentile-distribution plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] ReportError),
}

/// One realtime configuration to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    /// Ticks per second.
    pub rate_hz: f64,
    /// Ticks.
    pub steps: u64,
    /// Sense-to-act deadline, ms.
    pub deadline_ms: f64,
    /// Under a CPU load on every core.
    pub loaded: bool,
    /// Under the kernel's scheduling (SCHED_OTHER, any CPU) instead of the configured
    /// `[realtime]` settings, to show what those buy.
    pub kernel: bool,
}

impl Case {
    /// A file-name key, e.g. `1000hz-load`.
    pub fn key(&self) -> String {
        let kernel = if self.kernel { "-kernel" } else { "" };
        format!("{}hz-{}{kernel}", self.rate_hz.round(), if self.loaded { "load" } else { "idle" })
    }

    /// A table label, e.g. `1 kHz, load`.
    pub fn label(&self) -> String {
        let rate = if self.rate_hz >= 1000.0 {
            format!("{} kHz", self.rate_hz / 1000.0)
        } else {
            format!("{} Hz", self.rate_hz)
        };
        let kernel = if self.kernel { ", kernel sched" } else { "" };
        format!("{rate}, {}{kernel}", if self.loaded { "load" } else { "idle" })
    }

    fn seconds(&self) -> f64 {
        self.steps as f64 / self.rate_hz
    }
}

/// The cases of a plan: 33 Hz and 1 kHz, idle and loaded, under the configured settings; and
/// 1 kHz idle and loaded under the kernel's scheduling.
pub fn cases(opts: &BenchOptions) -> Vec<Case> {
    let (slow, fast) = match (opts.quick, opts.full) {
        (_, true) => (40_000, 100_000),
        (true, false) => (300, 5_000),
        (false, false) => (2_000, 100_000),
    };
    let mut v = Vec::new();
    for (rate_hz, steps, deadline_ms) in [(33.0, slow, 30.0), (1000.0, fast, 1.0)] {
        for loaded in [false, true] {
            v.push(Case { rate_hz, steps, deadline_ms, loaded, kernel: false });
        }
    }
    // Shorter: the point is the comparison, and the kernel's scheduling loses ticks by the hundred.
    let steps = if opts.quick { fast } else { fast / 5 };
    for loaded in [false, true] {
        v.push(Case { rate_hz: 1000.0, steps, deadline_ms: 1.0, loaded, kernel: true });
    }
    v
}

/// One realtime pipeline run and the timer loop beside it.
#[derive(Debug, Clone)]
pub struct RtRun {
    /// What was run.
    pub case: Case,
    /// The load, if any (what it was).
    pub load: Option<String>,
    /// Ticks the arm completed.
    pub ticks: u64,
    /// Deadline misses (no action in time, or sense-to-act past the deadline).
    pub misses: u64,
    /// Sense-to-act of the ticks whose action arrived, ns.
    pub sense_to_act: LatencySummary,
    /// The same as a distribution, for the plot.
    pub distribution: Option<Hgrm>,
    /// The timer loop beside the run.
    pub floor: FloorFigures,
    /// What each role obtained of its real-time settings (`summary.json`'s `realtime`), if the
    /// roles applied them.
    pub obtained: Option<BTreeMap<String, RtObtained>>,
}

impl RtRun {
    /// Misses per tick.
    pub fn miss_rate(&self) -> f64 {
        self.misses as f64 / self.ticks.max(1) as f64
    }

    /// The pipeline's miss rate over the floor's; `None` if the floor lost no tick (then any
    /// pipeline miss is the pipeline's own).
    pub fn ratio(&self) -> Option<f64> {
        (self.floor.misses > 0).then(|| self.miss_rate() / self.floor.miss_rate())
    }
}

/// A timer loop run alone.
#[derive(Debug, Clone)]
pub struct AloneFloor {
    /// e.g. `SCHED_FIFO 50, load`.
    pub label: String,
    /// A file-name key, e.g. `fifo-load`.
    pub key: String,
    /// What it measured.
    pub figures: FloorFigures,
}

/// The realtime figures.
pub struct Realtime {
    /// The pipeline runs.
    pub runs: Vec<RtRun>,
    /// The timer loops alone.
    pub alone: Vec<AloneFloor>,
    /// What the load was.
    pub load: String,
    /// The files written (histograms and plots).
    pub written: Vec<PathBuf>,
}

/// The priority of the timer loop beside a run: above every role, as `cyclictest -p 99`, so
/// that it measures what the machine (hypervisor, kernel, other tenants) does to a wake-up, not
/// what the pipeline it runs beside does.
const FLOOR_PRIORITY: i32 = 99;

/// Runs every case and the lone timer loops; `arm` is the arm's real-time settings: the timer
/// loop beside a configured run runs on the arm's CPUs, at [`FLOOR_PRIORITY`].
pub fn run(out: &Path, opts: &BenchOptions, arm: &RoleRealtime) -> Result<Realtime, RealtimeError> {
    // Every timer loop's interval log counts from here, so that the logs line up.
    let started = SystemTime::now();
    let latency = out.join("latency");
    std::fs::create_dir_all(&latency)
        .map_err(|source| RealtimeError::CreateDir { path: latency.clone(), source })?;
    let mut written = Vec::new();
    let mut load_kind = String::new();

    // The timer loops alone, 1 kHz: the default scheduling against SCHED_FIFO, idle and loaded.
    let alone_s = if opts.quick {
        3
    } else if opts.full {
        30
    } else {
        10
    };
    let mut alone = Vec::new();
    for loaded in [false, true] {
        let load = loaded.then(|| Load::start(Duration::from_secs(2 * alone_s + 10)));
        if let Some(l) = &load {
            load_kind = l.describe().to_string();
        }
        for (policy, priority) in [(Policy::Other, 0), (Policy::Fifo, super::pipeline::FIFO_PRIORITY)] {
            let key = format!("{}-{}", policy.name(), if loaded { "load" } else { "idle" });
            let name = format!("floor-alone-{key}");
            eprintln!("  timer loop alone, 1 kHz, {key}, {alone_s} s ...");
            let settings = RoleRealtime { policy, priority, ..RoleRealtime::default() };
            let figures = floor::run(&name, 1000.0, Duration::from_secs(alone_s), &settings)?;
            let label = format!(
                "{}{}, {}",
                if policy == Policy::Other {
                    "SCHED_OTHER".to_string()
                } else {
                    format!("SCHED_FIFO {priority}")
                },
                if figures.rt.complete() { "" } else { " (refused)" },
                if loaded { "load" } else { "idle" }
            );
            written.extend(write_floor(&latency, &figures, started)?);
            alone.push(AloneFloor { label, key, figures });
        }
        drop(load);
    }

    let mut runs = Vec::new();
    for case in cases(opts) {
        eprintln!(
            "  realtime pipeline, {}, {} ticks ({:.0} s) ...",
            case.label(),
            case.steps,
            case.seconds()
        );
        let limit = Duration::from_secs_f64(case.seconds() + 60.0);
        let load = case.loaded.then(|| Load::start(limit));
        if let Some(l) = &load {
            load_kind = l.describe().to_string();
        }
        let name = format!("bench-rt-{}", case.key());
        let cpus = if case.kernel { Vec::new() } else { arm.cpus.clone() };
        let settings = RoleRealtime {
            policy: Policy::Fifo,
            priority: FLOOR_PRIORITY,
            cpus,
            mlockall: false,
            prefault: true,
            // System-wide while any process holds it: the pipeline's roles hold it for the
            // floor too, which is what the floor then measures.
            wakeup_latency_us: if case.kernel { WakeupLatency::Kernel } else { arm.wakeup_latency_us },
        };
        let floor = floor::start(&format!("floor-{}", case.key()), case.rate_hz, limit, &settings)?;
        let mut args: Vec<String> = [
            "--mode",
            "realtime",
            "--rate",
            &case.rate_hz.to_string(),
            "--steps",
            &case.steps.to_string(),
            "--set",
            &format!("run.deadline_ms={:?}", case.deadline_ms),
        ]
        .map(String::from)
        .into();
        if case.kernel {
            for set in super::pipeline::kernel_overrides() {
                args.extend(["--set".to_string(), set]);
            }
        }
        let result = run_acrl(out, &name, &args);
        let floor = floor.finish()?;
        let load_what = load.as_ref().map(|l| l.describe().to_string());
        drop(load);
        let (dir, summary) = result?;
        let sense_to_act = *summary
            .latency_ns
            .get("sense_to_act")
            .ok_or_else(|| RealtimeError::NoSenseToAct { path: summary_path(&dir) })?;
        let distribution = Hgrm::read(&dir.join("latency").join("sense_to_act.hgrm")).ok();
        written.extend(keep_sense_to_act(&dir, &latency, &case.key())?);
        written.extend(write_floor(&latency, &floor, started)?);
        let run = RtRun {
            case,
            load: load_what,
            ticks: summary.steps,
            misses: summary.deadline_misses.unwrap_or(0),
            sense_to_act,
            distribution,
            floor,
            obtained: applied_realtime(&summary).then(|| summary.realtime.clone()),
        };
        eprintln!(
            "    {} ticks, {} misses, sense-to-act p99.9 {}; floor {} of {} wake-ups late",
            run.ticks,
            run.misses,
            human_ns(run.sense_to_act.p999 as f64),
            run.floor.misses,
            run.floor.wakes
        );
        runs.push(run);
    }
    written.extend(draw(out, &runs, &alone)?);
    Ok(Realtime { runs, alone, load: load_kind, written })
}

/// Writes a timer loop's histogram into `dir` as `<name>.hgrm` and `<name>.hlog`, the log
/// counting from `started` (the realtime part's start); returns the two paths.
fn write_floor(dir: &Path, f: &FloorFigures, started: SystemTime) -> Result<[PathBuf; 2], RealtimeError> {
    let interval = Interval { start: started, from: f.from, to: f.to };
    f.latency.write_files(dir, &interval).map_err(RealtimeError::Histogram)
}

/// Copies a pipeline run's sense-to-act histogram, both files the arm wrote, from the run
/// folder `run` into `dir` as `realtime-<key>.sense_to_act.hgrm` and `.hlog`; returns what it
/// copied (nothing of a run whose arm wrote none).
fn keep_sense_to_act(run: &Path, dir: &Path, key: &str) -> Result<Vec<PathBuf>, RealtimeError> {
    let mut copied = Vec::new();
    for ext in ["hgrm", "hlog"] {
        let from = run.join("latency").join(format!("sense_to_act.{ext}"));
        if from.exists() {
            let to = dir.join(format!("realtime-{key}.sense_to_act.{ext}"));
            std::fs::copy(&from, &to).map_err(|source| RealtimeError::Copy {
                from: from.clone(),
                to: to.clone(),
                source,
            })?;
            copied.push(to);
        }
    }
    Ok(copied)
}

/// The percentile-distribution plots: one per rate (the runs and their timer loops, with the
/// deadline), one of the lone timer loops (with the 1 ms period).
fn draw(out: &Path, runs: &[RtRun], alone: &[AloneFloor]) -> Result<Vec<PathBuf>, RealtimeError> {
    let mut written = Vec::new();
    let mut rates: Vec<f64> = runs.iter().map(|r| r.case.rate_hz).collect();
    rates.dedup();
    for rate in rates {
        let mine: Vec<&RtRun> = runs.iter().filter(|r| r.case.rate_hz == rate).collect();
        let mut curves = Vec::new();
        for r in &mine {
            if let Some(h) = &r.distribution {
                curves.push(curve_as(h, &format!("pipeline sense-to-act, {}", r.case.label())));
            }
            let floor = Hgrm::of(&r.floor.latency)?;
            curves.push(curve_as(&floor, &format!("timer loop wake-up beside it, {}", r.case.label())));
        }
        let deadline_us = mine[0].case.deadline_ms * 1e3;
        let levels =
            [Level { label: format!("deadline {}", plots::us_label(deadline_us)), value_us: deadline_us }];
        let path = out.join(format!("realtime_{}hz.png", rate.round()));
        let title =
            format!("Realtime at {} Hz: sense-to-act and the machine's wake-up latency", rate.round());
        plots::latency_distribution(&path, &title, &curves, &levels)?;
        written.push(path);
    }
    if !alone.is_empty() {
        let curves = alone
            .iter()
            .map(|a| Ok(curve_as(&Hgrm::of(&a.figures.latency)?, &format!("timer loop alone, {}", a.label))))
            .collect::<Result<Vec<Curve>, HgrmError>>()?;
        let levels = [Level { label: "one period (1 ms)".into(), value_us: 1000.0 }];
        let path = out.join("floor_1000hz.png");
        plots::latency_distribution(&path, "Timer loop alone at 1 kHz: wake-up latency", &curves, &levels)?;
        written.push(path);
    }
    Ok(written)
}

fn rate(r: f64) -> String {
    format!("{:.3}%", r * 100.0)
}

impl Realtime {
    /// The figures as a table.
    pub fn table(&self) -> String {
        let mut t = format!(
            "Realtime sense-to-act (every role and the recorder; load: {}).\n\
             Beside each run, a timer loop at the same rate on the arm's CPUs, SCHED_FIFO 99; its misses are wake-ups\n\
             more than one period late, the pipeline's are ticks whose action missed the deadline:\n",
            if self.load.is_empty() { "none" } else { &self.load }
        );
        t += &format!(
            "  {:<29} {:>7} {:>9} {:>9} {:>9} {:>9} {:>7} {:>8}  | {:>9} {:>9} {:>7} {:>8} | {:>6}\n",
            "run",
            "ticks",
            "p50",
            "p99",
            "p99.9",
            "max",
            "misses",
            "rate",
            "fl p99.9",
            "fl max",
            "fl miss",
            "fl rate",
            "ratio"
        );
        for r in &self.runs {
            let s = &r.sense_to_act;
            let f = &r.floor;
            let ratio = match r.ratio() {
                Some(x) => format!("{x:.2}"),
                None if r.misses == 0 => "0/0".into(),
                None => "inf".into(),
            };
            t += &format!(
                "  {:<29} {:>7} {:>9} {:>9} {:>9} {:>9} {:>7} {:>8}  | {:>9} {:>9} {:>7} {:>8} | {:>6}\n",
                r.case.label(),
                r.ticks,
                human_ns(s.p50 as f64),
                human_ns(s.p99 as f64),
                human_ns(s.p999 as f64),
                human_ns(s.max as f64),
                r.misses,
                rate(r.miss_rate()),
                human_ns(f.latency.value_at_quantile(0.999) as f64),
                human_ns(f.latency.max() as f64),
                f.misses,
                rate(f.miss_rate()),
                ratio
            );
        }
        t += "Timer loop alone, 1 kHz (wake-up latency; misses: more than 1 ms late):\n";
        for a in &self.alone {
            let f = &a.figures;
            let h = &f.latency;
            t += &format!(
                "  {:<26} p50 {:>9}  p99 {:>9}  p99.9 {:>9}  max {:>9}  misses {:>5} of {:>6} ({})\n",
                a.label,
                human_ns(h.value_at_quantile(0.5) as f64),
                human_ns(h.value_at_quantile(0.99) as f64),
                human_ns(h.value_at_quantile(0.999) as f64),
                human_ns(h.max() as f64),
                f.misses,
                f.wakes,
                rate(f.miss_rate())
            );
        }
        t
    }

    /// The figures for `bench.json` (ns).
    pub fn report(&self) -> RealtimeReport {
        let runs = self
            .runs
            .iter()
            .map(|r| RtRunReport {
                case: r.case.key(),
                rate_hz: r.case.rate_hz,
                steps: r.case.steps,
                deadline_ns: (r.case.deadline_ms * 1e6) as u64,
                load: r.load.clone(),
                kernel_scheduling: r.case.kernel,
                ticks: r.ticks,
                misses: r.misses,
                miss_rate: r.miss_rate(),
                sense_to_act_ns: r.sense_to_act,
                floor: FloorReport::of(&r.floor),
                miss_ratio_to_floor: r.ratio(),
                realtime_obtained: r.obtained.clone(),
            })
            .collect();
        let timer_alone = self
            .alone
            .iter()
            .map(|a| AloneReport {
                floor: FloorReport::of(&a.figures),
                case: a.key.clone(),
                label: a.label.clone(),
            })
            .collect();
        RealtimeReport { load: self.load.clone(), runs, timer_alone }
    }
}

/// The realtime figures in `bench.json` (ns).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealtimeReport {
    /// What the load was; empty if no case ran loaded.
    pub load: String,
    pub runs: Vec<RtRunReport>,
    pub timer_alone: Vec<AloneReport>,
}

/// One realtime pipeline run and the timer loop beside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RtRunReport {
    /// [`Case::key`].
    pub case: String,
    pub rate_hz: f64,
    pub steps: u64,
    pub deadline_ns: u64,
    pub load: Option<String>,
    pub kernel_scheduling: bool,
    pub ticks: u64,
    pub misses: u64,
    pub miss_rate: f64,
    pub sense_to_act_ns: LatencySummary,
    pub floor: FloorReport,
    /// Null if the timer loop lost no tick.
    pub miss_ratio_to_floor: Option<f64>,
    /// Null if the roles did not apply their `[realtime]` settings.
    pub realtime_obtained: Option<BTreeMap<String, RtObtained>>,
}

/// A timer loop run alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AloneReport {
    #[serde(flatten)]
    pub floor: FloorReport,
    /// e.g. `fifo-load`.
    pub case: String,
    /// e.g. `SCHED_FIFO 50, load`.
    pub label: String,
}

/// What a timer loop measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FloorReport {
    pub rate_hz: f64,
    pub wakes: u64,
    pub misses: u64,
    pub miss_rate: f64,
    pub wake_latency_ns: LatencySummary,
    /// What the loop's thread obtained of its real-time settings.
    pub realtime: RtObtained,
}

impl FloorReport {
    fn of(f: &FloorFigures) -> Self {
        Self {
            rate_hz: f.rate_hz,
            wakes: f.wakes,
            misses: f.misses,
            miss_rate: f.miss_rate(),
            wake_latency_ns: f.latency.summary(),
            realtime: f.rt.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use base64::Engine as _;
    use hdrhistogram::Histogram;
    use hdrhistogram::serialization::Deserializer;
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};

    /// The one interval of an `.hlog`, read back with HdrHistogram's interval log reader: its
    /// tag, start since the log's base time, and histogram.
    fn read_hlog(path: &Path) -> (String, Duration, Histogram<u64>) {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut intervals = IntervalLogIterator::new(&bytes).filter_map(|e| match e.expect("a valid log") {
            LogEntry::Interval(i) => Some(i),
            _ => None,
        });
        let i = intervals.next().expect("an interval");
        assert!(intervals.next().is_none(), "{}: more than one interval", path.display());
        let raw = base64::engine::general_purpose::STANDARD.decode(i.encoded_histogram()).expect("base64");
        let h = Deserializer::new().deserialize(&mut &raw[..]).expect("a histogram");
        (i.tag().expect("a tag").as_str().to_owned(), i.start_timestamp(), h)
    }

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("acrl-bench-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_timer_loop_s_hgrm_has_an_hlog_of_the_same_count_and_p99() {
        let started = SystemTime::now();
        let f = floor::run("floor-1000hz-idle", 1000.0, Duration::from_millis(300), &RoleRealtime::default())
            .unwrap();
        let dir = scratch("floor");
        let [hgrm_path, hlog_path] = write_floor(&dir, &f, started).unwrap();
        assert_eq!(hgrm_path, dir.join("floor-1000hz-idle.hgrm"));
        assert_eq!(hlog_path, dir.join("floor-1000hz-idle.hlog"));

        let hgrm = Hgrm::read(&hgrm_path).unwrap();
        let (tag, from, logged) = read_hlog(&hlog_path);
        assert_eq!(tag, "floor-1000hz-idle");
        assert_eq!((hgrm.total_count, logged.len()), (f.wakes, f.wakes));
        assert_eq!(f.wakes, 300);
        assert!(from <= f.from.duration_since(started).unwrap() + Duration::from_millis(1), "{from:?}");
        // The .hgrm gives the distribution at its percentile steps: the log's p99 lies between
        // the step below 99 % and the one at or above it (0.16 % apart there), and is the loop's.
        let p99_us = logged.value_at_quantile(0.99) as f64 / 1e3;
        let below = hgrm.steps.iter().rev().find(|s| s.percentile < 0.99).unwrap().value_us;
        assert!(below <= p99_us && p99_us <= hgrm.value_at(0.99), "{below} {p99_us} {}", hgrm.value_at(0.99));
        assert_eq!(logged.value_at_quantile(0.99), f.latency.summary().p99);
        assert_eq!(logged.max() as f64 / 1e3, hgrm.max_us);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_run_s_sense_to_act_is_kept_in_both_forms() {
        let (run, dir) = (scratch("run"), scratch("kept"));
        std::fs::create_dir_all(run.join("latency")).unwrap();
        std::fs::create_dir_all(&dir).unwrap();
        // A run whose arm wrote nothing: nothing to keep, and no error.
        assert!(keep_sense_to_act(&run, &dir, "33hz-idle").unwrap().is_empty());

        let mut h = acrl_shared::latency::LatencyHistogram::new("sense_to_act");
        (1..=1000).for_each(|us| h.record(us * 1000));
        let now = SystemTime::now();
        h.write_files(&run.join("latency"), &Interval { start: now, from: now, to: now }).unwrap();
        let kept = keep_sense_to_act(&run, &dir, "33hz-idle").unwrap();
        assert_eq!(
            kept,
            [
                dir.join("realtime-33hz-idle.sense_to_act.hgrm"),
                dir.join("realtime-33hz-idle.sense_to_act.hlog")
            ]
        );
        assert_eq!(Hgrm::read(&kept[0]).unwrap().total_count, 1000);
        let (tag, _, logged) = read_hlog(&kept[1]);
        assert_eq!((tag.as_str(), logged.len()), ("sense_to_act", 1000));
        assert_eq!(logged.value_at_quantile(0.99), h.summary().p99);
        std::fs::remove_dir_all(&run).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
