//! Why a command of `acrl` failed, and why a value of `--mode`, `--reward` or `--human` (or of
//! `acrl swap`) names nothing. A message holds its source's, as the project's errors do, so
//! that `acrl: <error>` is the whole of what the user reads.

use crate::bench::BenchError;
use crate::bench::ring::RingError;
use crate::devices::{PreflightError, SimDeviceError};
use crate::experiment::ExperimentError;
use crate::pipeline::control::ControlError;
use crate::pipeline::live::LiveError;
use crate::pipeline::ops::RunOpError;
use crate::pipeline::supervisor::SupervisorError;
use crate::pipeline::watch::ViewError;
use crate::record::RecordError;
use crate::reference::ReferenceError;
use crate::report::ReportError;
use crate::study::StudyError;
use crate::study::sweep::Point;
use acrl_reward::UnknownSource;
use acrl_shared::ConfigError;
use std::path::PathBuf;

/// A source or mode on the command line that is not one.
#[derive(Debug, thiserror::Error)]
pub enum ArgError {
    /// A `--mode` other than lockstep or realtime.
    #[error("unknown mode '{0}' (expected lockstep or realtime)")]
    UnknownMode(String),
    /// A reward source that is neither built in nor `exec:`.
    #[error("{0}, exec:COMMAND or ros2[:NAMESPACE]")]
    UnknownReward(#[source] UnknownSource),
    /// A `ros2:NAMESPACE` reward source whose namespace is not a ROS 2 one.
    #[error(
        "ros2:{0}: a namespace is '/' and names of letters, digits and underscores, e.g. ros2:/acrl_reward"
    )]
    Namespace(String),
    /// This program's own path, for the relay's command.
    #[error("cannot find this program's path for the ROS 2 reward relay: {0}")]
    NoExecutable(#[source] std::io::Error),
    /// A human feedback source that is neither built in nor `exec:`.
    #[error("unknown human feedback source '{0}' (expected teacher, keyboard, none or exec:COMMAND)")]
    UnknownHuman(String),
    /// An `exec:` without the command to run.
    #[error("exec: needs a command, e.g. exec:'{example}'")]
    NoCommand {
        /// A command of the kind asked for.
        example: &'static str,
    },
}

/// Why a command failed.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The configuration (file, `--set`, flags) was refused.
    #[error("invalid configuration: {0}")]
    Config(#[from] ConfigError),
    /// The configuration of one point of a study's sweep was refused.
    #[error("sweep point {}: invalid configuration: {source}", point.label())]
    SweepPoint {
        /// The point.
        point: Point,
        /// What its configuration got wrong.
        source: ConfigError,
    },
    /// A source or mode that names nothing.
    #[error(transparent)]
    Arg(#[from] ArgError),
    /// A `--timeout` that is no duration.
    #[error("--timeout {seconds}: not a number of seconds")]
    Timeout {
        /// The value given.
        seconds: f64,
        /// Why it is none.
        source: std::time::TryFromFloatSecsError,
    },
    /// `acrl swap` of something that cannot be swapped.
    #[error("cannot swap '{what}': expected reward or feedback")]
    SwapWhat {
        /// What was asked for.
        what: String,
    },
    /// The run's supervisor refused the swap.
    #[error("swap refused: {message}")]
    SwapRefused {
        /// The supervisor's reason.
        message: String,
    },
    /// `acrl sim-device` of a serial device without the path to link it at.
    #[error("sim-device {kind} needs --link PATH")]
    NoLink {
        /// The device asked for.
        kind: String,
    },
    /// A finished file that `acrl recover --out` copies could not be copied.
    #[error("{}: cannot copy to {}: {source}", from.display(), to.display())]
    Copy {
        /// The file.
        from: PathBuf,
        /// Where it was to go.
        to: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// `--live` (or `record.live`) with `--no-record`: the recorder serves the live view.
    #[error("record.live: the live view is served by the recorder; drop --no-record")]
    LiveWithoutRecord,
    /// The run ended early because a device went away; the summary was written.
    #[error(
        "device lost{}, the arm held from then on: {fault}",
        tick.map_or(String::new(), |t| format!(" at tick {t}"))
    )]
    DeviceLost {
        /// The tick of the loss, if known.
        tick: Option<u64>,
        /// What the device's backend said.
        fault: String,
    },
    /// `acrl experiment --trials 0`.
    #[error("--trials must be at least 1")]
    NoTrials,
    /// `acrl experiment --conditions` naming none.
    #[error("--conditions names no condition")]
    NoConditions,
    /// What `acrl layouts` or `acrl list --json` prints could not be written as JSON.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A run's status could not be asked, or a swap sent.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// `acrl stop` or `acrl logs` failed.
    #[error(transparent)]
    RunOp(#[from] RunOpError),
    /// `acrl watch` failed.
    #[error(transparent)]
    View(#[from] ViewError),
    /// A member of the bench's ring failed.
    #[error(transparent)]
    Ring(#[from] RingError),
    /// A simulated device failed.
    #[error(transparent)]
    SimDevice(#[from] SimDeviceError),
    /// No bridge reached through `--connect` answered for the run (or for any run).
    #[error(
        "no {} answered through {endpoint} within 5 s: is its bridge on (acrl run --zenoh), and \
         its endpoint this one?",
        run.as_ref().map_or("bridged run".to_string(), |r| format!("run {r}"))
    )]
    NoRemoteRun { endpoint: String, run: Option<String> },
    /// The bridge's Zenoh session on the client's side failed.
    #[error(transparent)]
    Zenoh(#[from] acrl_bridge::role::BridgeError),
    /// The keyboard on another host failed.
    #[error(transparent)]
    RemoteKeyboard(#[from] crate::dashboard::remote::RemoteKeyboardError),
    /// The keys of `[feedback.keys]` cannot be used.
    #[error(transparent)]
    Keys(#[from] crate::dashboard::keys::KeysError),
    /// A device of the configuration is missing or unusable.
    #[error(transparent)]
    Preflight(#[from] PreflightError),
    /// The live view's address cannot be served.
    #[error(transparent)]
    Live(#[from] LiveError),
    /// The run failed under its supervisor.
    #[error(transparent)]
    Supervisor(#[from] SupervisorError),
    /// The bench failed.
    #[error(transparent)]
    Bench(#[from] BenchError),
    /// An MCAP file could not be read or finished.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// A run folder's figures could not be drawn.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// The command line's reference could not be written.
    #[error(transparent)]
    Reference(#[from] ReferenceError),
    /// A study's sweep, conditions or plan were refused, or it failed.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// An experiment's or a study's outputs could not be written.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
}
