//! `acrl list`, `acrl stop` and `acrl logs`: the runs of this machine (of this iceoryx2
//! domain), found by their supervisors' nodes; stopping one as Ctrl-C stops it, and reading its
//! roles' logs, from another terminal.

use super::control::{self, StatusReport};
use super::ipc;
use acrl_shared::services::{RunNameError, check_run_name, node_name};
use rustix::event::{PollFd, PollFlags, Timespec, poll};
use rustix::process::{Pid, PidfdFlags, Signal, pidfd_open};
use serde::Serialize;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Why `acrl stop` or `acrl logs` could not do what it was asked; each names the run.
#[derive(Debug, thiserror::Error)]
pub enum RunOpError {
    /// A run name that no run can have.
    #[error(transparent)]
    BadName(#[from] RunNameError),
    /// No run of that name; the runs that are running.
    #[error("no run named '{run}' is running ({present})")]
    NotRunning {
        /// The name asked for.
        run: String,
        /// "running: a, b", or "no run is running".
        present: String,
    },
    /// A step on the run's supervisor process that the system refused.
    #[error("run '{run}' (pid {pid}): {what}{source}")]
    Process {
        /// The run.
        run: String,
        /// Its supervisor.
        pid: u32,
        /// What was being done.
        what: &'static str,
        /// The system's reason.
        source: std::io::Error,
    },
    /// The run did not stop in time.
    #[error("run '{run}' (pid {pid}) did not stop within {within:?}")]
    NoStop {
        /// The run.
        run: String,
        /// Its supervisor.
        pid: u32,
        /// How long it was given.
        within: Duration,
    },
    /// Its status could not be asked.
    #[error(transparent)]
    Status(#[from] control::ControlError),
    /// A role with no log.
    #[error("run '{run}' has no role '{role}' with a log (roles: {})", roles.join(", "))]
    NoSuchRole {
        /// The run.
        run: String,
        /// The role asked for.
        role: String,
        /// The roles with a log.
        roles: Vec<String>,
    },
    /// A log that could not be read.
    #[error("{}: {source}", path.display())]
    Log {
        /// The log.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// What was read could not be printed.
    #[error("cannot print the logs: {0}")]
    Print(std::io::Error),
}

/// The version of `acrl list --json`'s layout.
pub const LIST_SCHEMA: u32 = 1;

/// The role name of the supervisor's node, `acrl/<run>/supervisor`.
const SUPERVISOR: &str = "supervisor";

/// One run: its supervisor's pid and, if it answered, its status.
#[derive(Debug, Clone, Serialize)]
pub struct RunEntry {
    pub run: String,
    /// The pid of `acrl run`.
    pub pid: u32,
    /// None if the supervisor did not answer (it is starting or stopping).
    pub status: Option<StatusReport>,
}

/// `acrl list --json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunList {
    pub schema_version: u32,
    pub runs: Vec<RunEntry>,
}

/// The runs whose supervisor is alive, by name, with its pid.
pub fn supervisors() -> Vec<(String, u32)> {
    ipc::init_logging();
    // Node names are `acrl/<run>/<role>`: the run is what lies between the two ends.
    let (head, tail) = (node_name("", ""), format!("/{SUPERVISOR}"));
    let head = &head[..head.len() - 1];
    let mut runs: Vec<(String, u32)> = ipc::live_nodes(head)
        .into_iter()
        .filter_map(|(name, pid)| Some((name.strip_prefix(head)?.strip_suffix(&tail)?.to_string(), pid)))
        .collect();
    runs.sort();
    runs.dedup();
    ipc::remove_idle_iceoryx2_files();
    runs
}

/// The process id of the supervisor (`acrl run`) of run `run`; if no such run is running, an
/// error naming it and the runs that are.
pub fn supervisor_of(run: &str) -> Result<u32, RunOpError> {
    let runs = supervisors();
    if let Some((_, pid)) = runs.iter().find(|(name, _)| name == run) {
        return Ok(*pid);
    }
    let present = if runs.is_empty() {
        "no run is running".to_string()
    } else {
        let names: Vec<&str> = runs.iter().map(|(name, _)| name.as_str()).collect();
        format!("running: {}", names.join(", "))
    };
    Err(RunOpError::NotRunning { run: run.to_string(), present })
}

/// Every running run with its status.
pub fn list() -> RunList {
    let runs = supervisors()
        .into_iter()
        .map(|(run, pid)| {
            let status = control::status(&run).ok().map(|r| StatusReport::new(&run, &r));
            RunEntry { run, pid, status }
        })
        .collect();
    RunList { schema_version: LIST_SCHEMA, runs }
}

/// The runs as a table: name, pid, mode, tick of steps, sources, processes running.
pub fn format_list(list: &RunList) -> String {
    if list.runs.is_empty() {
        return "no run is running\n".into();
    }
    let mut s = format!(
        "{:<20} {:>8}  {:<9} {:>21}  {:<12} {:<9} {}\n",
        "run", "pid", "mode", "tick", "reward", "human", "processes"
    );
    for r in &list.runs {
        let Some(st) = &r.status else {
            s += &format!("{:<20} {:>8}  (not answering: starting or stopping)\n", r.run, r.pid);
            continue;
        };
        let up = st.processes.iter().filter(|p| p.state == "running").count();
        s += &format!(
            "{:<20} {:>8}  {:<9} {:>21}  {:<12} {:<9} {up} of {} running\n",
            r.run,
            r.pid,
            st.mode,
            format!("{} of {}", st.tick, st.steps),
            st.reward,
            st.human_feedback,
            st.processes.len()
        );
    }
    s
}

/// Stops run `run` as Ctrl-C does (its summary, histograms and recording are written) and
/// waits up to `timeout` for `acrl run` to exit; returns its pid.
pub fn stop(run: &str, timeout: Duration) -> Result<u32, RunOpError> {
    check_run_name(run)?;
    let pid = supervisor_of(run)?;
    let refused = |what: &'static str, e: rustix::io::Errno| RunOpError::Process {
        run: run.to_string(),
        pid,
        what,
        source: e.into(),
    };
    let raw = Pid::from_raw(pid as i32).ok_or_else(|| refused("", rustix::io::Errno::SRCH))?;
    // A pidfd, opened before the signal, becomes readable when that very process exits, even
    // if its pid is reused.
    let fd = pidfd_open(raw, PidfdFlags::empty()).map_err(|e| refused("", e))?;
    rustix::process::kill_process(raw, Signal::INT).map_err(|e| refused("", e))?;
    let wait = Timespec { tv_sec: timeout.as_secs() as i64, tv_nsec: i64::from(timeout.subsec_nanos()) };
    let mut fds = [PollFd::new(&fd, PollFlags::IN)];
    match poll(&mut fds, Some(&wait)) {
        Ok(n) if n > 0 => Ok(pid),
        Ok(_) => Err(RunOpError::NoStop { run: run.to_string(), pid, within: timeout }),
        Err(e) => Err(refused("waiting for it to stop: ", e)),
    }
}

/// The log file of each process of run `run` (where its standard error goes), by role, in the
/// order of the status; the processes of a role in the middle of a swap share one.
pub fn log_files(run: &str) -> Result<Vec<(String, PathBuf)>, RunOpError> {
    let report = StatusReport::new(run, &control::status(run)?);
    let mut files: Vec<(String, PathBuf)> = Vec::new();
    for p in report.processes {
        let Some(pid) = p.pid else { continue };
        let Ok(path) = std::fs::read_link(format!("/proc/{pid}/fd/2")) else { continue };
        if path.extension().is_some_and(|e| e == "log") && files.iter().all(|(_, f)| *f != path) {
            files.push((p.role, path));
        }
    }
    Ok(files)
}

/// Prints the logs of run `run` (of `role` only, if given) to `out`, each line that does not
/// name its role after its role's name when there are several; with `follow`, goes on
/// printing what is added until the run ends.
pub fn logs(run: &str, role: Option<&str>, follow: bool, out: &mut dyn Write) -> Result<(), RunOpError> {
    check_run_name(run)?;
    let mut files = log_files(run)?;
    if let Some(role) = role {
        let roles: Vec<String> = files.iter().map(|(r, _)| r.clone()).collect();
        files.retain(|(r, _)| r == role);
        if files.is_empty() {
            return Err(RunOpError::NoSuchRole { run: run.to_string(), role: role.to_string(), roles });
        }
    }
    let end = follow
        .then(|| supervisor_of(run).ok())
        .flatten()
        .and_then(|pid| pidfd_open(Pid::from_raw(pid as i32)?, PidfdFlags::empty()).ok());
    let prefix = files.len() > 1;
    let mut read = vec![0u64; files.len()];
    let mut drain = |read: &mut [u64]| -> Result<(), RunOpError> {
        for ((role, path), done) in files.iter().zip(read.iter_mut()) {
            let text =
                new_lines(path, done).map_err(|source| RunOpError::Log { path: path.clone(), source })?;
            for line in text.lines() {
                // A log line names its role already; a program of the user's prints as it likes.
                let named = crate::logging::parse_line(line).is_some_and(|l| l.name == *role);
                let line = if prefix && !named { format!("{role}: {line}\n") } else { format!("{line}\n") };
                out.write_all(line.as_bytes()).map_err(RunOpError::Print)?;
            }
        }
        out.flush().map_err(RunOpError::Print)
    };
    loop {
        drain(&mut read)?;
        let Some(fd) = &end else { return Ok(()) };
        // Until the run ends, look for new lines five times a second; then the last ones.
        let mut fds = [PollFd::new(fd, PollFlags::IN)];
        if poll(&mut fds, Some(&Timespec { tv_sec: 0, tv_nsec: 200_000_000 })).unwrap_or(1) > 0 {
            return drain(&mut read);
        }
    }
}

/// The whole lines of `path` after byte `done`, which moves past them (a line still being
/// written waits for its end).
fn new_lines(path: &Path, done: &mut u64) -> std::io::Result<String> {
    let mut f = std::fs::File::open(path)?;
    f.seek(SeekFrom::Start(*done))?;
    let mut bytes = Vec::new();
    f.read_to_end(&mut bytes)?;
    let whole = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    *done += whole as u64;
    Ok(String::from_utf8_lossy(&bytes[..whole]).into_owned())
}
