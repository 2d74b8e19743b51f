//! What stops a role process, each naming the run, file, service or tick at fault.

use crate::results::ResultsError;
use acrl_shared::config::ConfigError;
use acrl_shared::services::RunNameError;
use acrl_shared::state_file::StateFileError;
use acrl_shared::storage::NoSpace;
use std::path::PathBuf;
use std::time::Duration;

/// Why a role process stopped before its work was done.
#[derive(Debug, thiserror::Error)]
pub enum RoleError {
    /// Joining: no run of that name is running.
    #[error("no run named '{run}' is running (start one with `acrl run --name {run}`, or see `acrl status`)")]
    NoSuchRun { run: String },
    /// Joining: the supervisor did not say where the run's folder is.
    #[error("the supervisor of run '{run}' did not send its run info")]
    NoRunInfo { run: String },
    /// Joining: the run info names no usable folder.
    #[error("the run info of run '{run}' carries no valid run folder")]
    NoRunFolder { run: String },
    /// The run's resolved configuration cannot be read.
    #[error("{}: cannot read the run's configuration: {source}", path.display())]
    ReadConfig { path: PathBuf, source: std::io::Error },
    /// The run's resolved configuration does not load.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A service of the run could not be opened, sent on or received from.
    #[error(transparent)]
    Ipc(#[from] crate::ipc::IpcError),
    /// The process could not set up how it learns of a stop or its supervisor's death.
    #[error(transparent)]
    Watch(#[from] crate::orphan::WatchError),
    /// A WaitSet could not be made or waited on.
    #[error("{what}: {detail}")]
    Wait { what: &'static str, detail: String },
    /// The role's state file is unusable or could not be written.
    #[error(transparent)]
    State(#[from] StateFileError),
    /// The role's state does not encode or decode.
    #[error("{}: {detail}", path.display())]
    StateCodec { path: PathBuf, detail: String },
    /// The role's results could not be written.
    #[error(transparent)]
    Results(#[from] ResultsError),
    /// A latency histogram could not be written.
    #[error("{}: {detail}", path.display())]
    Histogram { path: PathBuf, detail: String },
    /// A device failed (the message names it).
    #[error("{0}")]
    Device(String),
    /// A role built outside this crate failed (the bridge to Zenoh): its own error, kept.
    #[error(transparent)]
    Other(Box<dyn std::error::Error + Send + Sync>),
    /// A sample that the role cannot take.
    #[error("{topic} sample of tick {tick}: {detail}")]
    BadSample { topic: &'static str, tick: u64, detail: String },
    /// The warm-up round did not close.
    #[error("the loop did not close within {0:?} of warm-up: is every role running? (see the logs)")]
    WarmupTimeout(Duration),
    /// A stop request came before the loop had started.
    #[error("interrupted during {0}")]
    Interrupted(&'static str),
    /// What the role was started with cannot be used.
    #[error("{0}")]
    Usage(String),
    /// The run it was started for has a name no run can have.
    #[error(transparent)]
    RunName(#[from] RunNameError),
    /// The person's terminal (the keyboard role) could not be read or drawn on.
    #[error("{what}: {source}")]
    Terminal { what: &'static str, source: std::io::Error },
    /// The keyboard's dashboard stopped before the keyboard did.
    #[error("the dashboard {0}")]
    Dashboard(&'static str),
    /// A file of the run could not be written: the disk is full.
    #[error(transparent)]
    NoSpace(#[from] NoSpace),
    /// The recorder's own work failed: its recording could not be written or finished, or
    /// its live view not served (that error kept as the source; a full disk is
    /// [`Self::NoSpace`]).
    #[error(transparent)]
    Recording(Box<dyn std::error::Error + Send + Sync + 'static>),
}

impl RoleError {
    /// The full disk that stopped the role, if that is what did: the run then stops, as a
    /// restart would fail the same way.
    pub fn no_space(&self) -> Option<&NoSpace> {
        match self {
            Self::NoSpace(e)
            | Self::State(StateFileError::NoSpace(e))
            | Self::Results(ResultsError::NoSpace(e)) => Some(e),
            _ => None,
        }
    }
}

/// For callers outside the roles (the supervisor, the benches) that report messages.
impl From<RoleError> for String {
    fn from(e: RoleError) -> Self {
        e.to_string()
    }
}

/// A WaitSet attachment or wait that failed.
pub(super) fn wait_error(
    what: &'static str,
) -> impl Fn(iceoryx2::waitset::WaitSetAttachmentError) -> RoleError {
    move |e| RoleError::Wait { what, detail: format!("{e:?}") }
}
