//! A role process's session with its run: it joins a running pipeline by its run name, reads
//! the run's folder and resolved configuration from the supervisor's info service, announces
//! itself on the status service, keeps its outboxes alive until it is let go, and writes its
//! results.

use super::error::RoleError;
use super::state::Persist;
use super::wait::{STOP_REQUESTED, Wakeups, waitset};
use crate::ipc::IpcError;
use crate::ipc::{Inbox, Ipc, Outbox, Refresh, init_logging};
use crate::results::{RESULTS_SCHEMA, RoleReport, write_report};
use crate::rt::{self, RtObtained};
use acrl_shared::Config;
use acrl_shared::clock::{now_ns, wall_time_of};
use acrl_shared::latency::{Interval, LatencyHistogram};
use acrl_shared::messages::{Header, RoleStatus, RunInfo};
use acrl_shared::services::{Role, Topic, check_run_name};
use acrl_shared::storage;
use iceoryx2::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Duration;

/// How long a role waits for the supervisor's run info before giving up.
const INFO_TIMEOUT: Duration = Duration::from_secs(10);
/// How long a finished role waits to be let go, at most.
const LINGER_LIMIT: Duration = Duration::from_secs(30);

/// A role's view of the run it is part of.
pub struct Session {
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
    /// When this process joined the run: its histograms' interval starts there.
    joined_ns: u64,
}

/// How often a role tells the supervisor how far it is, at most.
const PROGRESS_EVERY_NS: u64 = 100_000_000;

impl Session {
    /// Joins run `run` as `role`.
    pub fn attach(role: Role, run: &str, generation: u32) -> Result<Self, RoleError> {
        init_logging();
        let joined_ns = now_ns();
        check_run_name(run)?;
        let ipc = Ipc::new(run, role.name())?;
        if !ipc.run_exists(run)? {
            return Err(RoleError::NoSuchRun { run: run.to_string() });
        }
        let (info, dir, cfg) = run_config(&ipc)?;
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
            joined_ns,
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

    /// Announces [`RoleStatus::RUNNING`] at most every [`PROGRESS_EVERY_NS`] (the supervisor's
    /// progress bar and `acrl status` show it), with the tick of the newest state on the disk:
    /// a tick the role reports as done survives a power cut. The state saved last becomes the
    /// next checkpoint ([`Persist::checkpoint`]).
    pub fn progress(&mut self, persist: &mut Persist) {
        if now_ns().saturating_sub(self.announced_ns) >= PROGRESS_EVERY_NS {
            self.report(persist, RoleStatus::RUNNING);
        }
    }

    /// Announces `state` with the tick of the newest state on the disk (0 before the first).
    pub fn report(&mut self, persist: &mut Persist, state: u32) {
        let tick = persist.checkpoint().unwrap_or(0);
        self.announce(state, tick);
    }

    /// The run-wide refresh event: the supervisor fires it after a restarted role is ready,
    /// and every role then offers its recent samples again ([`Outbox::refresh`]).
    pub fn refresh_listener(&self) -> Result<iceoryx2::port::listener::Listener<crate::ipc::Svc>, IpcError> {
        self.ipc.event_listener(Topic::Refresh)
    }

    /// A publisher on a data topic, kept alive with the process: its last samples (a run's
    /// end mark above all) stay available to subscribers that connect late, which
    /// [`Self::linger`] offers them on every refresh event.
    pub fn outbox<T: std::fmt::Debug + ZeroCopySend + Copy + 'static>(
        &self,
        topic: Topic,
    ) -> Result<std::rc::Rc<Outbox<T>>, IpcError> {
        let out = std::rc::Rc::new(self.ipc.outbox::<T>(topic)?);
        self.kept.borrow_mut().push(out.clone());
        Ok(out)
    }

    /// Offers the last samples of every kept outbox again (on a refresh event).
    pub fn refresh_outboxes(&self) {
        for out in self.kept.borrow().iter() {
            out.refresh();
        }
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
        let Ok(wakeups) = Wakeups::attach(&ws, &[&refresh]) else { return };
        let until = std::time::Instant::now() + LINGER_LIMIT;
        loop {
            self.refresh_outboxes();
            let left = until.saturating_duration_since(std::time::Instant::now());
            match wakeups.wait(Some(left)) {
                Ok(w) if !w.stop && !left.is_zero() => {}
                _ => return,
            }
        }
    }

    /// Writes this role's latency histograms (`latency/<name>.hgrm` and, as one interval from
    /// the process's start until now with the run's start as the log's, `latency/<name>.hlog`)
    /// and its results (`results/<role>.json`) into the run folder.
    pub fn write_results<T: Serialize>(
        &self,
        ticks: u64,
        histograms: &[LatencyHistogram],
        of_role: T,
    ) -> Result<(), RoleError> {
        rt::leave();
        let interval = Interval {
            start: wall_time_of(self.epoch_ns),
            from: wall_time_of(self.joined_ns),
            to: wall_time_of(now_ns()),
        };
        let latency = self.dir.join("latency");
        for h in histograms {
            h.write_files(&latency, &interval).map_err(|e| match storage::no_space(&e.path, &e.source) {
                Some(full) => RoleError::NoSpace(full),
                None => RoleError::Histogram { path: e.path, detail: e.source.to_string() },
            })?;
        }
        let report = RoleReport {
            schema_version: RESULTS_SCHEMA,
            role: self.role.name().to_string(),
            pid: std::process::id(),
            generation: self.generation,
            ticks,
            latency_ns: histograms.iter().map(|h| (h.name().to_string(), h.summary())).collect(),
            realtime: Some(self.realtime.clone()),
            rss_kib: None,
            of_role,
        };
        Ok(write_report(&self.dir, &report)?)
    }
}

/// The supervisor's [`RunInfo`] of the run `ipc` is in, its run folder and its resolved
/// configuration (`config.toml` there).
pub fn run_config(ipc: &Ipc) -> Result<(RunInfo, PathBuf, Config), RoleError> {
    let info = read_run_info(ipc)?;
    let dir = info.dir().ok_or_else(|| RoleError::NoRunFolder { run: ipc.run().to_string() })?;
    let config_path = dir.join("config.toml");
    let text = std::fs::read_to_string(&config_path)
        .map_err(|source| RoleError::ReadConfig { path: config_path.clone(), source })?;
    let cfg = Config::from_resolved(&text, &config_path.display().to_string())?;
    Ok((info, dir, cfg))
}

/// Waits for the supervisor's [`RunInfo`] (kept as history on the info service).
fn read_run_info(ipc: &Ipc) -> Result<RunInfo, RoleError> {
    let inbox: Inbox<RunInfo> = ipc.inbox(Topic::Info, 4)?;
    let deadline = std::time::Instant::now() + INFO_TIMEOUT;
    loop {
        if let Some(info) = inbox.receive()? {
            return Ok(info);
        }
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() {
            return Err(RoleError::NoRunInfo { run: ipc.run().to_string() });
        }
        // The supervisor re-offers its history to new subscribers and wakes them.
        let _ = inbox.listener().timed_wait(|_| {}, left.min(Duration::from_millis(100)));
        if ipc.node().wait(Duration::ZERO).is_err() {
            return Err(RoleError::Interrupted("joining the run"));
        }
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
