//! What ends a run under its supervisor, or refuses a request to it; each names the run, role,
//! service, file or source at fault.

use super::folder::FolderError;
use crate::pipeline::ipc::IpcError;
use crate::pipeline::orphan::WatchError;
use crate::pipeline::results::ResultsError;
use crate::pipeline::runtime::RoleError;
use crate::pipeline::summary::SummaryError;
use crate::record::RecordError;
use acrl_shared::config::RestartPolicy;
use acrl_shared::services::{Role, RunNameError};
use rustix::process::Signal;
use std::path::PathBuf;
use std::process::ExitStatus;

/// Why the supervisor could not start, run or finish a run, or refused an `acrl swap`.
#[derive(Debug, thiserror::Error)]
pub enum SupervisorError {
    /// A service of the run could not be opened, sent on or received from.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The supervisor could not set up how it learns of a stop request.
    #[error(transparent)]
    Watch(#[from] WatchError),
    /// A WaitSet could not be made.
    #[error(transparent)]
    Role(#[from] RoleError),
    /// A run name that no run can have.
    #[error(transparent)]
    BadName(#[from] RunNameError),
    /// The keyboard feedback asked for a lockstep run, whose pace no person can follow.
    #[error("--human keyboard needs --mode realtime: a person cannot keep up with lockstep")]
    KeyboardLockstep,
    /// The keyboard feedback asked for without a terminal to read the keys from.
    #[error("{}", crate::pipeline::roles::keyboard::NO_TTY)]
    NoTty,
    /// Another run of the same name has live nodes: the two would share services.
    #[error("a run named '{run}' is already running: {}; choose another --name", nodes.join(", "))]
    AlreadyRunning {
        /// The run's name.
        run: String,
        /// Its live nodes, each with its process id.
        nodes: Vec<String>,
    },
    /// The run folder cannot take the run.
    #[error(transparent)]
    Folder(#[from] FolderError),
    /// The run folder's path could not be resolved.
    #[error("{}: {source}", path.display())]
    RunFolder {
        /// The folder given.
        path: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// The run folder's path does not fit the run info that the roles read it from.
    #[error("the run folder path {} is too long", path.display())]
    PathTooLong {
        /// The folder.
        path: PathBuf,
    },
    /// The handler that tells SIGINT from SIGTERM could not be installed.
    #[error("cannot watch for {signal:?}: {source}")]
    StopSignal {
        /// The signal.
        signal: Signal,
        /// The system's reason.
        source: std::io::Error,
    },
    /// The run's control service has a name iceoryx2 refuses.
    #[error("{service}: {detail}")]
    ControlName {
        /// The service's name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// The run's control service could not be created.
    #[error("cannot create the control service {service}: {detail}")]
    ControlCreate {
        /// The service's name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// The supervisor's server of the control service could not be created.
    #[error("cannot serve {service}: {detail}")]
    ControlServe {
        /// The service's name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A request could not be received from the control service.
    #[error("control service: {detail}")]
    ControlReceive {
        /// iceoryx2's error.
        detail: String,
    },
    /// The WaitSet refused the status service or the supervisor's period.
    #[error("{detail}")]
    Attach {
        /// iceoryx2's error.
        detail: String,
    },
    /// A role's log could not be opened for its process.
    #[error("{}: {source}", path.display())]
    Log {
        /// The log.
        path: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// The executable to start the built-in roles from could not be found.
    #[error("cannot find the acrl executable: {0}")]
    NoExecutable(#[source] std::io::Error),
    /// A role's process could not be started.
    #[error("cannot start the {} process: {source}", role.name())]
    Start {
        /// The role.
        role: Role,
        /// The system's reason.
        source: std::io::Error,
    },
    /// Roles that did not say they were ready in time.
    #[error("roles did not become ready: {}", roles.join(", "))]
    NotReady {
        /// The roles still pending.
        roles: Vec<&'static str>,
    },
    /// A role's process that exited by itself before it was ready: a bad configuration, a
    /// missing device.
    #[error("the {} process exited during start-up ({status}):\n{log}", role.name())]
    StartupExit {
        /// The role.
        role: Role,
        /// How it ended.
        status: ExitStatus,
        /// The last lines of its log.
        log: String,
    },
    /// A role could not write: the disk is full, and a restart would fail the same way.
    #[error(
        "the {} process could not write: {cause}; the run stops (the state files and the finished \
         recording segments are kept: free some space and run again with the same --name and --out to resume)",
        role.name()
    )]
    NoSpace {
        /// The role.
        role: Role,
        /// Its own last message, or the run folder and its free space.
        cause: String,
    },
    /// A role's process exited and its restart policy does not restart it.
    #[error("the {} process exited ({status}) and its restart policy is {policy:?}:\n{log}", role.name())]
    NotRestarted {
        /// The role.
        role: Role,
        /// How it ended.
        status: ExitStatus,
        /// Its policy.
        policy: RestartPolicy,
        /// The last lines of its log.
        log: String,
    },
    /// A role's process exited once more than `supervisor.max_restarts` allows.
    #[error("the {} process exited ({status}) after {restarts} restarts, the limit:\n{log}", role.name())]
    RestartLimit {
        /// The role.
        role: Role,
        /// How it ended.
        status: ExitStatus,
        /// The restarts it had.
        restarts: u32,
        /// The last lines of its log.
        log: String,
    },
    /// A role failed the same way `supervisor.max_same_failures` times in a row: a restart
    /// would not help.
    #[error(
        "the {} process failed the same way {limit} times in a row ({status}), and is not \
         restarted again (supervisor.max_same_failures){said}",
        role.name()
    )]
    SameFailure {
        /// The role.
        role: Role,
        /// `supervisor.max_same_failures`.
        limit: u32,
        /// How it ended the last time.
        status: ExitStatus,
        /// The last lines of its log after a colon, or nothing.
        said: String,
    },
    /// A control request of a kind this supervisor does not know.
    #[error("unknown request {kind}")]
    UnknownRequest {
        /// The request's kind.
        kind: u32,
    },
    /// A swap to an `exec:` source that came without its command.
    #[error("no command given for an exec: {what} source")]
    NoCommand {
        /// `reward` or `feedback`.
        what: &'static str,
    },
    /// A swap to a reward source code that no source has.
    #[error("unknown reward source {code}")]
    UnknownReward {
        /// The code asked for.
        code: u32,
    },
    /// A swap to a feedback source code that no source has.
    #[error("unknown feedback source {code}")]
    UnknownFeedback {
        /// The code asked for.
        code: u32,
    },
    /// A reward swap asked for while the last one has not delivered yet.
    #[error("a reward swap is already under way")]
    SwapUnderWay,
    /// The run's summary could not be composed.
    #[error(transparent)]
    Summary(#[from] SummaryError),
    /// The run's recording could not be read for the summary.
    #[error(transparent)]
    Recording(#[from] RecordError),
    /// The summary could not be written.
    #[error(transparent)]
    Results(#[from] ResultsError),
}
