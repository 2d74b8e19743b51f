//! What every role process starts from: it joins a running pipeline by its run name, reads
//! the run's folder and resolved configuration from the supervisor's info service, and
//! announces itself on the status service.

use super::ipc::{Inbox, Ipc, Outbox, Refresh, init_logging};
use super::rt::{self, RtObtained};
use acrl_shared::Config;
use acrl_shared::clock::now_ns;
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::{Header, RoleStatus, RunInfo};
use acrl_shared::services::{Role, Topic, check_run_name};
use iceoryx2::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How long a role waits for the supervisor's run info before giving up.
const INFO_TIMEOUT: Duration = Duration::from_secs(10);
/// How long a finished role waits to be let go, at most.
const LINGER_LIMIT: Duration = Duration::from_secs(30);

/// A role's view of the run it is part of.
pub struct RoleContext {
    /// Which role this process plays.
    pub role: Role,
    /// The run folder.
    pub dir: PathBuf,
    /// The run's resolved configuration.
    pub cfg: Config,
    /// The run's epoch: tick k of a realtime run senses at `epoch_ns + k / rate`.
    pub epoch_ns: u64,
    /// This process's generation (incremented by the supervisor on every restart or swap).
    pub generation: u32,
    /// The process's iceoryx2 node.
    pub ipc: Ipc,
    /// What the process obtained of its `[realtime]` settings (applied when it attached).
    pub realtime: RtObtained,
    status: Outbox<RoleStatus>,
    /// The data outboxes of the role, kept alive until the process ends (see [`Self::linger`]).
    kept: std::cell::RefCell<Vec<std::rc::Rc<dyn Refresh>>>,
    status_seq: u64,
    /// When the role last told the supervisor how far it is.
    announced_ns: u64,
}

/// How often a role tells the supervisor how far it is, at most.
const PROGRESS_EVERY_NS: u64 = 100_000_000;

impl RoleContext {
    /// Joins run `run` as `role`.
    pub fn attach(role: Role, run: &str, generation: u32) -> Result<Self, String> {
        init_logging();
        check_run_name(run)?;
        let ipc = Ipc::new(run, role.name())?;
        if !ipc.run_exists(run)? {
            return Err(format!(
                "no run named '{run}' is running (start one with `acrl run --name {run}`, or see `acrl status`)"
            ));
        }
        let info = read_run_info(&ipc)?;
        let dir = info.dir().ok_or("the run info carries no valid run folder")?;
        let config_path = dir.join("config.toml");
        let text = std::fs::read_to_string(&config_path)
            .map_err(|e| format!("{}: cannot read the run's configuration: {e}", config_path.display()))?;
        let cfg =
            Config::from_resolved(&text, &config_path.display().to_string()).map_err(|e| e.to_string())?;
        let status = ipc.outbox::<RoleStatus>(Topic::Status)?;
        // Before any thread starts and before the loop: scheduling, affinity, locked memory.
        let realtime = rt::apply(role.name(), &cfg.realtime.for_role(role));
        let epoch_ns = info.header.t_origin_ns;
        let kept = std::cell::RefCell::new(Vec::new());
        Ok(Self {
            role,
            dir,
            cfg,
            epoch_ns,
            generation,
            ipc,
            realtime,
            status,
            status_seq: 0,
            kept,
            announced_ns: 0,
        })
    }

    /// Announces `state` with the last completed `tick` to the supervisor.
    pub fn announce(&mut self, state: u32, tick: u64) {
        let now = now_ns();
        let status = RoleStatus {
            header: Header::new(self.status_seq, now, now),
            tick,
            role: self.role.code(),
            pid: std::process::id(),
            state,
            generation: self.generation,
        };
        self.status_seq += 1;
        self.announced_ns = now;
        // Status is advisory: a full or missing supervisor must not stop the role.
        let _ = self.status.send(status);
    }

    /// Announces [`RoleStatus::RUNNING`] with the last completed `tick`, at most every
    /// [`PROGRESS_EVERY_NS`]: the supervisor's progress bar and `acrl status` show it.
    pub fn progress(&mut self, tick: u64) {
        if now_ns().saturating_sub(self.announced_ns) >= PROGRESS_EVERY_NS {
            self.announce(RoleStatus::RUNNING, tick);
        }
    }

    /// The run-wide refresh event: the supervisor fires it after a restarted role is ready,
    /// and every role then offers its recent samples again ([`super::ipc::Outbox::refresh`]).
    pub fn refresh_listener(&self) -> Result<iceoryx2::port::listener::Listener<super::ipc::Svc>, String> {
        self.ipc.event_listener(Topic::Refresh)
    }

    /// A publisher on a data topic, kept alive with the process: its last samples (a run's
    /// end mark above all) stay available to subscribers that connect late, which
    /// [`Self::linger`] offers them on every refresh event.
    pub fn outbox<T: std::fmt::Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic,
    ) -> Result<std::rc::Rc<Outbox<T>>, String> {
        let out = std::rc::Rc::new(self.ipc.outbox::<T>(topic)?);
        self.kept.borrow_mut().push(out.clone());
        Ok(out)
    }

    /// Waits, after the role's work is done, until the process is asked to stop (the
    /// supervisor's SIGTERM), for at most [`LINGER_LIMIT`]. Meanwhile, on each refresh event
    /// (the supervisor fires them while the run finishes), it offers its samples again: a
    /// subscriber that was asleep when a new publisher sent its first and last sample has
    /// connected only since, and receives it this way.
    pub fn linger(&self) {
        if STOP_REQUESTED.load(std::sync::atomic::Ordering::Relaxed) {
            // The stop request was already taken by the role's own wait: nothing will come.
            return;
        }
        let (Ok(refresh), Ok(ws)) = (self.refresh_listener(), waitset()) else {
            // Returns early, with an error, on SIGTERM or SIGINT: the expected way out.
            let _ = self.ipc.node().wait(LINGER_LIMIT);
            return;
        };
        let Ok(guard) = ws.attach_notification(&refresh) else { return };
        let attached = [(&guard, &refresh)];
        let until = std::time::Instant::now() + LINGER_LIMIT;
        loop {
            for out in self.kept.borrow().iter() {
                out.refresh();
            }
            let left = until.saturating_duration_since(std::time::Instant::now());
            match wait_attached(&ws, &attached, Some(left)) {
                Ok(w) if !w.stop && !left.is_zero() => {}
                _ => return,
            }
        }
    }

    /// Writes this role's results and latency histograms into the run folder.
    pub fn write_results(&self, results: &RoleResults) -> Result<(), String> {
        for h in &results.histograms {
            let path = self.dir.join("latency").join(format!("{}.hgrm", h.name()));
            h.write_hgrm(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        let dir = self.dir.join("results");
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let path = dir.join(format!("{}.json", self.role.name()));
        let mut value = results.to_json(self.role, self.generation);
        if let Some(obj) = value.as_object_mut() {
            obj.insert("realtime".into(), serde_json::to_value(&self.realtime).expect("plain data"));
        }
        let json = serde_json::to_string_pretty(&value).expect("plain data serializes");
        std::fs::write(&path, json + "\n").map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// Waits for the supervisor's [`RunInfo`] (kept as history on the info service).
fn read_run_info(ipc: &Ipc) -> Result<RunInfo, String> {
    let inbox: Inbox<RunInfo> = ipc.inbox(Topic::Info, 4)?;
    let deadline = std::time::Instant::now() + INFO_TIMEOUT;
    loop {
        if let Some(info) = inbox.receive()? {
            return Ok(info);
        }
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() {
            return Err(format!("the supervisor of run '{}' did not send its run info", ipc.run()));
        }
        // The supervisor re-offers its history to new subscribers and wakes them.
        let _ = inbox.listener().timed_wait(|_| {}, left.min(Duration::from_millis(100)));
        if ipc.node().wait(Duration::ZERO).is_err() {
            return Err("interrupted".into());
        }
    }
}

/// What a role reports at the end of its run.
#[derive(Default)]
pub struct RoleResults {
    /// Ticks the role completed.
    pub ticks: u64,
    /// Its latency histograms.
    pub histograms: Vec<LatencyHistogram>,
    /// Role-specific figures (MAEs, digest, counts).
    pub extra: BTreeMap<String, serde_json::Value>,
}

#[derive(Serialize)]
struct ResultsFile<'a> {
    schema_version: u32,
    role: &'a str,
    pid: u32,
    generation: u32,
    ticks: u64,
    latency_ns: BTreeMap<String, acrl_shared::latency::LatencySummary>,
    #[serde(flatten)]
    extra: &'a BTreeMap<String, serde_json::Value>,
}

impl RoleResults {
    fn to_json(&self, role: Role, generation: u32) -> serde_json::Value {
        let latency_ns = self.histograms.iter().map(|h| (h.name().to_string(), h.summary())).collect();
        serde_json::to_value(ResultsFile {
            schema_version: super::results::RESULTS_SCHEMA,
            role: role.name(),
            pid: std::process::id(),
            generation,
            ticks: self.ticks,
            latency_ns,
            extra: &self.extra,
        })
        .expect("plain data serializes")
    }
}

/// The inbound hop latency of a topic into a role: publish to receive, in ns.
pub fn hop_histogram(topic: Topic, role: Role) -> LatencyHistogram {
    LatencyHistogram::new(&format!("{}-{}", topic.name(), role.name()))
}

/// Records `now - t_pub` in `h`.
pub fn record_hop(h: &mut LatencyHistogram, header: &Header, now: u64) {
    h.record(now.saturating_sub(header.t_pub_ns));
}

/// Reads a role's results file.
pub fn read_results(dir: &Path, role: Role) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("results").join(format!("{}.json", role.name()))).ok()?;
    serde_json::from_str(&text).ok()
}

/// Whether the process was asked to terminate (SIGTERM or SIGINT), now or by a signal that an
/// earlier wait already took.
pub fn termination_requested(ipc: &Ipc) -> bool {
    if STOP_REQUESTED.load(std::sync::atomic::Ordering::Relaxed) {
        return true;
    }
    let stop = ipc.node().wait(Duration::ZERO).is_err();
    if stop {
        STOP_REQUESTED.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    stop
}

/// Builds a WaitSet that hands termination signals back to the caller.
pub fn waitset() -> Result<WaitSet<super::ipc::Svc>, String> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<super::ipc::Svc>()
        .map_err(|e| format!("cannot create a WaitSet: {e:?}"))
}

/// Set once this process has seen a request to stop (iceoryx2 hands a signal to one wait only).
static STOP_REQUESTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether a WaitSet wait ended because the process was asked to stop (SIGTERM, SIGINT).
pub fn asked_to_stop<E>(r: &Result<iceoryx2::waitset::WaitSetRunResult, E>) -> bool {
    use iceoryx2::waitset::WaitSetRunResult;
    let stop = matches!(r, Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt));
    if stop {
        STOP_REQUESTED.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    stop
}

/// What woke a [`wait_once`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Woken {
    /// The process was asked to stop (SIGTERM, SIGINT).
    pub stop: bool,
    /// Bit i is set if the i-th attachment fired.
    pub fired: u32,
}

impl Woken {
    /// Whether attachment `i` fired.
    pub fn fired(&self, i: usize) -> bool {
        self.fired & (1 << i) != 0
    }
}

/// Waits once on `ws` (at most `timeout`, if given) and consumes the wake-ups of
/// `listeners`; returns true if the process was asked to stop.
pub fn wait_once(
    ws: &WaitSet<super::ipc::Svc>,
    listeners: &[&iceoryx2::port::listener::Listener<super::ipc::Svc>],
    timeout: Option<Duration>,
) -> Result<bool, String> {
    let drain = |_| {
        for l in listeners {
            let _ = l.try_wait(|_| {});
        }
        CallbackProgression::Continue
    };
    let r = match timeout {
        Some(t) => ws.wait_and_process_once_with_timeout(drain, t),
        None => ws.wait_and_process_once(drain),
    };
    if asked_to_stop(&r) {
        return Ok(true);
    }
    r.map(|_| false).map_err(|e| format!("waiting for samples: {e:?}"))
}

/// Waits once on `ws` (at most `timeout`, if given) and consumes the wake-ups of the
/// attachments that fired, saying which.
pub fn wait_attached(
    ws: &WaitSet<super::ipc::Svc>,
    attached: &[(
        &WaitSetGuard<'_, '_, super::ipc::Svc>,
        &iceoryx2::port::listener::Listener<super::ipc::Svc>,
    )],
    timeout: Option<Duration>,
) -> Result<Woken, String> {
    let mut fired = 0u32;
    let on = |id: WaitSetAttachmentId<super::ipc::Svc>| {
        for (i, (guard, listener)) in attached.iter().enumerate() {
            if id.has_event_from(guard) {
                let _ = listener.try_wait(|_| {});
                fired |= 1 << i;
            }
        }
        CallbackProgression::Continue
    };
    let r = match timeout {
        Some(t) => ws.wait_and_process_once_with_timeout(on, t),
        None => ws.wait_and_process_once(on),
    };
    if asked_to_stop(&r) {
        return Ok(Woken { stop: true, fired });
    }
    r.map(|_| Woken { stop: false, fired }).map_err(|e| format!("waiting for samples: {e:?}"))
}
