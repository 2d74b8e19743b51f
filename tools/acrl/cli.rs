//! The command line: `acrl <command>`, parsed with clap.

mod error;

use error::{ArgError, CliError};

use crate::experiment::{self, ExperimentPlan};
use crate::pipeline::{orphan, roles, summary, supervisor};
use acrl_reward::RewardSource;
use acrl_shared::devices::{ArmBackend, EmgBackend};
use acrl_shared::flags::Flags;
use acrl_shared::messages::ControlRequest;
use acrl_shared::services::Role;
use acrl_shared::{Config, ConfigError, HumanSource, Mode};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Continuous actor-critic learning from EMG control and human feedback.
#[derive(Debug, Parser)]
#[command(name = "acrl", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the full pipeline: every role in its own process, over iceoryx2 shared memory.
    Run(RunArgs),
    /// Show the processes of a running pipeline, their restarts and the active sources.
    Status(StatusArgs),
    /// List the runs of this machine: name, pid, mode, tick, sources, processes.
    List(ListArgs),
    /// Stop a running pipeline as Ctrl-C does: its summary, histograms and recording are written.
    Stop(StopArgs),
    /// Print the logs of a running pipeline's roles (one role's with ROLE); --follow goes on
    /// until the run ends.
    Logs(LogsArgs),
    /// Watch a running pipeline's dashboard from another terminal, read-only.
    #[command(long_about = WATCH_ABOUT)]
    Watch(WatchArgs),
    /// Replace the reward or feedback source of a running pipeline while it learns.
    Swap(SwapArgs),
    /// Reproduce the paper's experiment (Figures 2 and 3) in one process.
    Experiment(ExperimentArgs),
    /// Test the paper's claims with statistics over independent seed blocks, beside the task's
    /// floors, optionally over a sweep of configuration values; write study.json, CSVs and figures.
    Study(StudyArgs),
    /// Measure speed, latency and memory; print tables and write bench.json, histograms and plots.
    Bench(BenchArgs),
    /// Draw a run folder's figures (latency distributions, per-tick latency, learning) as PNG.
    Report(ReportArgs),
    /// Finish an MCAP file whose writer died (a killed recorder, a full disk, a cut copy): its
    /// complete chunks kept, its summary and indexes written, as the MCAP CLI's `recover` does.
    #[command(long_about = RECOVER_ABOUT)]
    Recover(RecoverArgs),
    /// Role: EMG acquisition and conditioning, joining a running pipeline.
    Emg(RoleArgs),
    /// Role: state normalization and tile coding.
    Features(RoleArgs),
    /// Role: the reward source.
    Reward(RoleArgs),
    /// Role: the actor-critic learner.
    Learner(RoleArgs),
    /// Role: arm actuation (the clock of the loop).
    Arm(RoleArgs),
    /// Role: human feedback: the simulated teacher, or a person at this terminal (--keyboard),
    /// also from another host (--keyboard --connect ENDPOINT).
    Feedback(FeedbackArgs),
    /// Role: the MCAP recorder.
    Record(RoleArgs),
    /// Role: the bridge to Zenoh (acrl run --zenoh).
    Bridge(RoleArgs),
    /// A reward node of the run that relays each tick to a ROS 2 node and its reward back
    /// (`acrl run --reward ros2:NAMESPACE` starts it as `exec:`; see docs/zenoh.md).
    #[command(name = "ros2-reward")]
    Ros2Reward(Ros2RewardArgs),
    /// Print the payload layouts and service settings of this build as JSON, for a node
    /// written in another language (see docs/nodes.md).
    Layouts,
    /// A member of the bare iceoryx2 ring that `acrl bench` measures as the IPC floor.
    #[command(hide = true)]
    BenchRing(RingArgs),
    /// A simulated device on a pty, for tests and for trying the hardware backends without
    /// hardware: prints the path it serves, runs until SIGINT/SIGTERM or --unplug-after.
    #[command(hide = true)]
    SimDevice(SimDeviceArgs),
    /// Write the command line's reference from its definition: `cli.md` and the man pages
    /// (`man/acrl.1`, `man/acrl-<command>.1`) into --out (the repository's docs/ by default).
    #[command(hide = true)]
    Reference(ReferenceArgs),
}

#[derive(Debug, Args)]
struct ReferenceArgs {
    /// The folder to write into.
    #[arg(long, value_name = "DIR", default_value = "docs")]
    out: PathBuf,
}

#[derive(Debug, Args)]
struct SimDeviceArgs {
    /// `dynamixel` (a chain of XM430-W350s: the servos of --ids, or of the configuration's
    /// joints), `myo` (a BLED112 dongle with a Myo in range) or `nao` (a Nao's ALMotion on
    /// libqi serving every joint of its left arm, with devices.nao.python).
    kind: String,
    /// Where to link the device (the path to give `--arm dynamixel:PATH` or `--emg myo:PATH`).
    #[arg(long, value_name = "PATH")]
    link: Option<PathBuf>,
    /// For `nao`: where it listens (the URL to give `--arm nao:URL`).
    #[arg(long, default_value = "tcp://127.0.0.1:9559")]
    url: String,
    /// For `nao`: append every ALMotion call to this file (JSON lines).
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
    /// For `dynamixel`: the ids of the servos on the line, e.g. 1,2,3,4,5 (default: those of
    /// the configuration's joints, id 1 for the paper's one joint).
    #[arg(long, value_name = "ID,...", value_delimiter = ',')]
    ids: Vec<u8>,
    /// Vanish, as if unplugged, this many seconds after starting.
    #[arg(long, value_name = "SECONDS")]
    unplug_after: Option<f64>,
    /// For `dynamixel`, with --unplug-after: only the servo of this id vanishes (it stops
    /// answering), the rest of the chain and the line stay; the seconds count from the
    /// chain's first goals (the run's first tick), so that it vanishes mid-run.
    #[arg(long, value_name = "ID", requires = "unplug_after")]
    unplug_id: Option<u8>,
    /// The joints behind a `dynamixel` chain, the simulated person behind a `myo` (EMG
    /// parameters, each joint's channels and target, seed).
    #[command(flatten)]
    config: ConfigArgs,
}

#[derive(Debug, Args)]
struct Ros2RewardArgs {
    /// The namespace of the ROS 2 node's topics: it reads NAMESPACE/joint_state and answers
    /// on NAMESPACE/reward.
    #[arg(default_value = acrl_bridge::reward::DEFAULT_NAMESPACE, value_parser = parse_namespace)]
    namespace: String,
}

#[derive(Debug, Args)]
struct RingArgs {
    #[arg(long)]
    ring: String,
    /// 4: arm, features, reward, learner; 3: without the reward.
    #[arg(long, default_value_t = 4)]
    hops: usize,
    #[arg(long)]
    index: usize,
    #[arg(long)]
    rounds: u64,
}

#[derive(Debug, Args)]
struct RunArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Lockstep (as fast as the loop closes, reproducible to the bit) or realtime (at --rate).
    #[arg(long, value_parser = parse_mode)]
    mode: Option<Mode>,
    /// Control rate in realtime mode, Hz [default: run.rate_hz, 33].
    #[arg(long)]
    rate: Option<f64>,
    /// Ticks to run [default: run.steps, 40000].
    #[arg(long)]
    steps: Option<u64>,
    /// Seed of every random stream [default: run.seed, 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Reward source: fixed, relative, human, fixed+human, exec:COMMAND, a program of your
    /// own on the node contract (docs/nodes.md), or ros2[:NAMESPACE], a ROS 2 node on Zenoh
    /// (docs/zenoh.md) [default: run.reward, fixed+human].
    #[arg(long, value_name = "SOURCE", value_parser = parse_reward)]
    reward: Option<RewardArg>,
    /// Human feedback: teacher (simulated), keyboard, none, or exec:COMMAND, a teacher of your
    /// own on the node contract (docs/nodes.md) [default: run.human, teacher].
    #[arg(long, value_name = "SOURCE", value_parser = parse_human)]
    human: Option<HumanArg>,
    /// What moves the joints: sim, sim:three_link, dynamixel:PATH (a serial device),
    /// nao:tcp://HOST:PORT or ros2:CONTROLLER (a ros2_control arm on Zenoh) [default: devices.arm, sim].
    #[arg(long, value_name = "BACKEND", value_parser = |s: &str| s.parse::<ArmBackend>())]
    arm: Option<ArmBackend>,
    /// Where the EMG comes from: sim, myo:PATH (the BLED112 dongle), replay:FILE (a
    /// recording.mcap or a CSV) or zenoh:TOPIC (another host's) [default: devices.emg, sim].
    #[arg(long, value_name = "BACKEND", value_parser = |s: &str| s.parse::<EmgBackend>())]
    emg: Option<EmgBackend>,
    /// The run's name; its services live under acrl/<name>/ [default: acrl-<unix time>].
    #[arg(long)]
    name: Option<String>,
    /// The run folder [default: runs/<name>].
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Do not record the run (no recording.mcap).
    #[arg(long, conflicts_with = "live")]
    no_record: bool,
    /// Serve the run live to Foxglove ("Open connection", ws://ADDR): every channel of the
    /// recording, as it is written; port 0 takes any free port (the run folder's live.url
    /// tells which) [default ADDR: 127.0.0.1:8765; record.live].
    #[arg(long, value_name = "ADDR", num_args = 0..=1,
          default_missing_value = acrl_shared::recording::DEFAULT_LIVE_ADDR)]
    live: Option<std::net::SocketAddr>,
    /// Forget the state files of an earlier run in the same folder instead of resuming.
    #[arg(long)]
    fresh: bool,
    /// Carry the run to Zenoh with a `bridge` role: `/joint_states` in rmw_zenoh's
    /// conventions, for ROS 2 on other hosts. Without FILE it listens on bridge.listen
    /// (loopback only by default); FILE is a Zenoh configuration (JSON5), for TLS, access
    /// control or other endpoints [default: bridge.enabled, false].
    #[arg(long, value_name = "FILE")]
    zenoh: Option<Option<PathBuf>>,
}

/// A reward source on the command line: a built-in one or a program of the user's.
#[derive(Debug, Clone)]
enum RewardArg {
    BuiltIn(RewardSource),
    Exec(String),
}

fn parse_reward(s: &str) -> Result<RewardArg, ArgError> {
    if let Some(namespace) = s.strip_prefix(ROS2_REWARD).map(|rest| rest.strip_prefix(':').unwrap_or(rest)) {
        return ros2_relay(namespace).map(RewardArg::Exec);
    }
    match s.strip_prefix(acrl_shared::services::EXEC_PREFIX) {
        Some(c) if c.trim().is_empty() => Err(ArgError::NoCommand { example: "python3 my_reward.py" }),
        Some(c) => Ok(RewardArg::Exec(c.to_string())),
        None => s.parse().map(RewardArg::BuiltIn).map_err(ArgError::UnknownReward),
    }
}

/// The reward source of a ROS 2 node: `ros2` or `ros2:NAMESPACE`.
const ROS2_REWARD: &str = "ros2";

/// The command of the relay to the ROS 2 reward node on `namespace` (the default one if
/// empty): this program's `ros2-reward`, which is a reward node of the user's to the run.
fn ros2_relay(namespace: &str) -> Result<String, ArgError> {
    let namespace = if namespace.is_empty() { acrl_bridge::reward::DEFAULT_NAMESPACE } else { namespace };
    let namespace = parse_namespace(namespace)?;
    let exe = std::env::current_exe().map_err(ArgError::NoExecutable)?;
    let exe = exe.to_str().ok_or_else(|| ArgError::NoExecutable(std::io::Error::other("not UTF-8")))?;
    Ok(format!("'{}' ros2-reward {namespace}", exe.replace('\'', r"'\''")))
}

/// A ROS 2 namespace: `/` and then names of letters, digits and underscores, each not starting
/// with a digit, separated by `/`.
fn parse_namespace(s: &str) -> Result<String, ArgError> {
    let names = s.strip_prefix('/').map(|rest| rest.trim_end_matches('/'));
    let valid = names.is_some_and(|n| {
        n.split('/').all(|name| {
            name.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        })
    });
    if valid { Ok(s.trim_end_matches('/').to_string()) } else { Err(ArgError::Namespace(s.to_string())) }
}

fn parse_mode(s: &str) -> Result<Mode, ArgError> {
    match s {
        "lockstep" => Ok(Mode::Lockstep),
        "realtime" => Ok(Mode::Realtime),
        _ => Err(ArgError::UnknownMode(s.to_string())),
    }
}

/// A human feedback source on the command line: a built-in one or a program of the user's.
#[derive(Debug, Clone)]
enum HumanArg {
    BuiltIn(HumanSource),
    Exec(String),
}

fn parse_human(s: &str) -> Result<HumanArg, ArgError> {
    match s.strip_prefix(acrl_shared::services::EXEC_PREFIX) {
        Some(c) if c.trim().is_empty() => Err(ArgError::NoCommand { example: "python3 my_teacher.py" }),
        Some(c) => Ok(HumanArg::Exec(c.to_string())),
        None => HumanSource::from_name(s)
            .map(HumanArg::BuiltIn)
            .ok_or_else(|| ArgError::UnknownHuman(s.to_string())),
    }
}

#[derive(Debug, Args)]
struct StatusArgs {
    /// The running pipeline.
    #[arg(long)]
    run: String,
    /// Print the status as a JSON object (with a `schema_version`), for scripts.
    #[arg(long)]
    json: bool,
    /// Ask a run on another host, through its bridge's Zenoh endpoint (e.g. tcp/HOST:7447;
    /// the run has --zenoh).
    #[arg(long, value_name = "ENDPOINT")]
    connect: Option<String>,
}

#[derive(Debug, Args)]
struct ListArgs {
    /// Print the runs as a JSON object (with a `schema_version`), for scripts.
    #[arg(long)]
    json: bool,
    /// List the bridged runs that the Zenoh network at this endpoint reaches (e.g.
    /// tcp/HOST:7447), instead of this host's.
    #[arg(long, value_name = "ENDPOINT")]
    connect: Option<String>,
}

/// How long `--connect` asks before it says no run answered.
const REMOTE_PATIENCE: std::time::Duration = std::time::Duration::from_secs(5);

#[derive(Debug, Args)]
struct StopArgs {
    /// The running pipeline.
    #[arg(long)]
    run: String,
    /// How long to wait for it to finish, in seconds.
    #[arg(long, default_value_t = 30.0)]
    timeout: f64,
}

#[derive(Debug, Args)]
struct LogsArgs {
    /// The running pipeline.
    #[arg(long)]
    run: String,
    /// Only this role's log (arm, emg, features, reward, learner, feedback, record).
    role: Option<String>,
    /// Go on printing what the roles write until the run ends.
    #[arg(long, short)]
    follow: bool,
}

/// `acrl watch --help`.
const WATCH_ABOUT: &str = "Watch a running pipeline's dashboard from another terminal, read-only.

The view of the keyboard feedback (target and angle, mu and sigma, the reward and its source, \
the tick and its rate, misses, the presses the rewards carried, each process's state), for a run \
of any mode and any feedback source. It sends nothing and the run never waits for it: it reads \
lossy copies of the loop's samples, so a watcher that falls behind or stops loses samples \
instead of holding the loop up.

Keys: q, Esc or Ctrl-C leave; the run goes on. With several joints, Tab shows the next joint. When the run ends the watcher says so and exits \
with 0. It needs a terminal (stdin and stdout); without one it refuses, and `acrl status --run \
NAME` prints the run's state once. The run is found as `acrl list` finds it, in the iceoryx2 \
domain of ACRL_IPC_ROOT and ACRL_IPC_PREFIX if set.";

#[derive(Debug, Args)]
struct WatchArgs {
    /// The running pipeline (see `acrl list`).
    #[arg(long)]
    run: String,
    /// Watch a run on another host, through its bridge's Zenoh endpoint (e.g. tcp/HOST:7447;
    /// the run has --zenoh).
    #[arg(long, value_name = "ENDPOINT")]
    connect: Option<String>,
}

#[derive(Debug, Args)]
struct SwapArgs {
    /// The running pipeline.
    #[arg(long)]
    run: String,
    /// What to swap: `reward` (fixed, relative, human, fixed+human, exec:COMMAND,
    /// ros2[:NAMESPACE]) or
    /// `feedback` (teacher, keyboard, none).
    what: String,
    /// The new source.
    source: String,
}

/// A role of a running pipeline, run in this process.
#[derive(Debug, Args)]
struct RoleArgs {
    /// The name of the running pipeline to join.
    #[arg(long)]
    run: String,
    /// The process's generation (the supervisor counts restarts and swaps).
    #[arg(long, default_value_t = 0, hide = true)]
    generation: u32,
    /// For `reward`: the reward source; for `feedback`: teacher or keyboard [default: the run's].
    #[arg(long)]
    source: Option<String>,
    /// For `feedback`: read a person's key presses in this terminal (same as --source keyboard).
    #[arg(long)]
    keyboard: bool,
}

/// `acrl feedback`: a role of a running pipeline on this host, or a keyboard on another one.
#[derive(Debug, Args)]
struct FeedbackArgs {
    /// The name of the running pipeline to join, on this host.
    #[arg(long, required_unless_present = "connect")]
    run: Option<String>,
    /// The process's generation (the supervisor counts restarts and swaps).
    #[arg(long, default_value_t = 0, hide = true)]
    generation: u32,
    /// Teacher or keyboard [default: the run's].
    #[arg(long, conflicts_with = "connect")]
    source: Option<String>,
    /// Read a person's key presses in this terminal (same as --source keyboard).
    #[arg(long)]
    keyboard: bool,
    /// Give the presses to a run on another host, through its bridge's Zenoh endpoint, e.g.
    /// tcp/HOST:7447 (the run has --zenoh --human keyboard --set bridge.feedback=true).
    #[arg(long, value_name = "ENDPOINT", requires = "keyboard", conflicts_with = "run")]
    connect: Option<String>,
    /// With --connect: the run's ROS 2 domain (its bridge.domain_id).
    #[arg(long, default_value_t = 0, requires = "connect")]
    domain: u32,
    /// With --connect: the keys and their values from this configuration's [feedback] section
    /// [default: the paper's].
    #[arg(long, value_name = "FILE", requires = "connect")]
    config: Option<PathBuf>,
}

impl FeedbackArgs {
    fn role_args(&self) -> RoleArgs {
        RoleArgs {
            run: self.run.clone().unwrap_or_default(),
            generation: self.generation,
            source: self.source.clone(),
            keyboard: self.keyboard,
        }
    }
}

impl RoleArgs {
    fn options(&self) -> roles::RoleOptions {
        let source = if self.keyboard { Some("keyboard".to_string()) } else { self.source.clone() };
        roles::RoleOptions { generation: self.generation, source }
    }
}

#[derive(Debug, Args)]
struct BenchArgs {
    /// Output folder for bench.json, latency/*.hgrm and .hlog and the plots.
    #[arg(long, default_value = "runs/bench")]
    out: PathBuf,
    /// Fewer repetitions and short realtime runs (about 3 minutes in all).
    #[arg(long, conflicts_with = "full")]
    quick: bool,
    /// The goals' full lengths: 33 Hz for 40,000 ticks (20 minutes, idle and loaded) and
    /// 1 kHz for 100,000 (about an hour in all).
    #[arg(long)]
    full: bool,
    /// Run only these parts, comma-separated: inprocess, lockstep, realtime, memory, joints.
    #[arg(long, value_name = "PARTS", value_parser = crate::bench::Parts::parse)]
    only: Option<crate::bench::Parts>,
}

/// `acrl recover --help`.
const RECOVER_ABOUT: &str = "Finish an MCAP file whose writer died: a recording segment of a \
killed recorder, of a run stopped by a full disk, or a copy cut short. Its records are read in \
order up to the first one that is incomplete or damaged (the unfinished chunk a killed writer \
leaves, whose length was never written); every message of the complete chunks before it is kept, \
with its channel and schema, and the summary, its indexes and the end magic are written, so that \
any MCAP reader (Foxglove, the Python mcap package) opens the file. A run's own segments are \
finished by the next recorder or at the run's end; this is for files left by an older crash.

The file is rewritten in place (through a temporary file, renamed over it once synced: a kill \
meanwhile leaves it as it was), or written to --out. A file that is already finished is left \
alone. Exit status 1 if the file is not an MCAP file at all.";

#[derive(Debug, Args)]
struct RecoverArgs {
    /// The MCAP file.
    file: PathBuf,
    /// Write the finished file here instead of over FILE.
    #[arg(long, short, value_name = "OUT")]
    out: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct ReportArgs {
    /// A run folder (`acrl run --out`), or a bench folder.
    dir: PathBuf,
}

/// Where the configuration comes from; shared by every command that runs something.
#[derive(Debug, Args)]
pub struct ConfigArgs {
    /// A TOML file laid over the built-in config/paper.toml and config/realtime.toml.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override one parameter, e.g. --set learner.alpha_mu=0.01 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ConfigArgs {
    /// Loads the configuration with `extra` overrides after the user's, then the typed `flags`
    /// over both.
    pub fn load(&self, extra: &[String], flags: &Flags) -> Result<Config, ConfigError> {
        let mut all = self.set.clone();
        all.extend_from_slice(extra);
        Config::load_with(self.config.as_deref(), &all, flags)
    }
}

#[derive(Debug, Args)]
struct ExperimentArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Reward conditions to run, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "fixed,relative,human,fixed+human")]
    conditions: Vec<RewardSource>,
    /// Trials per condition; trial i uses seed S + i.
    #[arg(long, default_value_t = 10)]
    trials: u64,
    /// Steps per trial [default: run.steps of the config, 40000].
    #[arg(long)]
    steps: Option<u64>,
    /// Seed of the first trial [default: run.seed of the config].
    #[arg(long)]
    seed: Option<u64>,
    /// Output folder.
    #[arg(long, default_value = "runs/experiment")]
    out: PathBuf,
    /// Worker threads [default: one per core].
    #[arg(long)]
    jobs: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct StudyArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Which claims to test: the paper's (with the floors and the matched-scale control), or the
    /// feedback study's hypotheses (teachers with information, credit, H and its combinations;
    /// docs/study.md).
    #[arg(long, value_enum, default_value = "paper")]
    design: crate::study::design::Design,
    /// Learner conditions to run, comma-separated [default: the design's]: fixed, relative,
    /// human, fixed+human, or a condition of the feedback design (fh-direction, ...). The
    /// floors (still-arm, unlearned, oracle) and the matched controls the claims need always run.
    #[arg(long, value_delimiter = ',')]
    conditions: Vec<String>,
    /// Trials per condition in each block; trial i of block b uses seed S + 1000 b + i.
    #[arg(long, default_value_t = 30)]
    trials: u64,
    /// Independent seed blocks; a claim holds only where it holds in every one.
    #[arg(long, default_value_t = 3)]
    blocks: u64,
    /// Steps per trial [default: run.steps of the config, 40000].
    #[arg(long)]
    steps: Option<u64>,
    /// Seed of the first trial [default: run.seed of the config].
    #[arg(long)]
    seed: Option<u64>,
    /// Repeat the study at each value of a configuration key: KEY=V1,V2,... (repeatable; several
    /// keys give their grid, or each alone with --each).
    #[arg(long, value_name = "KEY=V1,V2,...")]
    sweep: Vec<crate::study::sweep::Axis>,
    /// Vary each --sweep key alone from the configuration instead of over their grid.
    #[arg(long, requires = "sweep")]
    each: bool,
    /// Output folder.
    #[arg(long, default_value = "runs/study")]
    out: PathBuf,
    /// Worker threads [default: one per core].
    #[arg(long)]
    jobs: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Runs the command line and reports errors on stderr.
pub fn main() -> ExitCode {
    let outcome = run_command(Cli::parse().command);
    match outcome {
        Ok(code) => code,
        Err(e) => {
            // Each message already holds its sources': walking the chain would repeat them.
            eprintln!("acrl: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The exit code of a run stopped by a signal, as shells give a command killed by it: 128 plus
/// the signal's number (130 for SIGINT, Ctrl-C; 143 for SIGTERM).
fn interrupted_code() -> ExitCode {
    let signal = supervisor::stop_signal().unwrap_or(rustix::process::Signal::INT.as_raw());
    ExitCode::from(u8::try_from(128 + signal).unwrap_or(u8::MAX))
}

/// What `acrl layouts` prints.
#[derive(serde::Serialize)]
struct Layouts {
    payloads: Vec<acrl_shared::layout::PayloadLayout>,
    services: crate::pipeline::ipc::ServiceSettings,
}

/// The one dispatch of the commands: each to its module.
/// The run and the roles give their own exit code, every other command succeeds or fails.
fn run_command(command: Command) -> Result<ExitCode, CliError> {
    match command {
        Command::Run(args) => return run_pipeline(args),
        // A role's error is the last line of its log.
        Command::Emg(a) => return Ok(run_role(Role::Emg, &a)),
        Command::Features(a) => return Ok(run_role(Role::Features, &a)),
        Command::Reward(a) => return Ok(run_role(Role::Reward, &a)),
        Command::Learner(a) => return Ok(run_role(Role::Learner, &a)),
        Command::Arm(a) => return Ok(run_role(Role::Arm, &a)),
        Command::Feedback(a) => match &a.connect {
            Some(endpoint) => {
                let cfg = acrl_shared::Config::load(a.config.as_deref(), &[])?;
                let bindings = crate::dashboard::KeyBindings::new(&cfg.feedback)?;
                println!("{}", crate::dashboard::remote::run(endpoint, a.domain, &bindings)?);
            }
            None => return Ok(run_role(Role::Feedback, &a.role_args())),
        },
        Command::Record(a) => return Ok(run_role(Role::Record, &a)),
        Command::Bridge(a) => return Ok(run_role(Role::Bridge, &a)),
        Command::Ros2Reward(a) => return Ok(run_ros2_reward(&a.namespace)),
        Command::Status(StatusArgs { run, json, connect: Some(endpoint) }) => {
            let found = acrl_bridge::status::ask(&endpoint, Some(&run), REMOTE_PATIENCE)?;
            let Some(status) = found.first() else {
                return Err(CliError::NoRemoteRun { endpoint, run: Some(run) });
            };
            if json {
                println!("{}", serde_json::to_string_pretty(status)?);
            } else {
                print!("{}", status.format(&endpoint));
            }
        }
        Command::List(ListArgs { json, connect: Some(endpoint) }) => {
            let found = acrl_bridge::status::ask(&endpoint, None, REMOTE_PATIENCE)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&found)?);
            } else if found.is_empty() {
                return Err(CliError::NoRemoteRun { endpoint, run: None });
            } else {
                for s in &found {
                    println!("{:<20} {:<9} tick {}/{}  ({endpoint})", s.run, s.mode, s.tick(), s.steps);
                }
            }
        }
        Command::Status(a) => {
            use crate::pipeline::control::{StatusReport, format_status};
            let r = crate::pipeline::control::status(&a.run)?;
            if a.json {
                print!("{}", StatusReport::new(&a.run, &r).to_json());
            } else {
                print!("{}", format_status(&a.run, &r));
            }
        }
        Command::List(a) => {
            let list = crate::pipeline::ops::list();
            if a.json {
                println!("{}", serde_json::to_string_pretty(&list)?);
            } else {
                print!("{}", crate::pipeline::ops::format_list(&list));
            }
        }
        Command::Stop(a) => {
            let timeout = std::time::Duration::try_from_secs_f64(a.timeout)
                .map_err(|source| CliError::Timeout { seconds: a.timeout, source })?;
            let pid = crate::pipeline::ops::stop(&a.run, timeout)?;
            eprintln!("stopped run '{}' (pid {pid})", a.run);
        }
        Command::Logs(a) => {
            crate::pipeline::ops::logs(&a.run, a.role.as_deref(), a.follow, &mut std::io::stdout())?;
        }
        Command::Watch(WatchArgs { run, connect: Some(endpoint) }) => {
            println!("{}", crate::pipeline::watch_remote::watch_remote(&endpoint, &run)?)
        }
        Command::Watch(a) => println!("{}", crate::pipeline::watch::watch(&a.run)?),
        Command::Swap(a) => run_swap(a)?,
        Command::Layouts => {
            let all = Layouts {
                payloads: acrl_shared::layout::payloads(),
                services: crate::pipeline::ipc::service_settings(),
            };
            println!("{}", serde_json::to_string_pretty(&all)?);
        }
        Command::BenchRing(a) => {
            let path = crate::bench::ring::Path::with_hops(a.hops)?;
            crate::bench::ring::member(&a.ring, path, a.index, a.rounds)?;
        }
        Command::SimDevice(a) => {
            let cfg = a.config.load(&[], &Flags::default())?;
            match (a.kind.as_str(), &a.link) {
                ("nao", _) => crate::devices::run_sim_nao(&a.url, a.log.as_deref(), &cfg)?,
                (kind, Some(link)) => {
                    let options = crate::devices::SimDeviceOptions {
                        ids: a.ids.clone(),
                        unplug_after_s: a.unplug_after,
                        unplug_id: a.unplug_id,
                    };
                    crate::devices::run_sim_device_with(kind, link, &options, &cfg)?;
                }
                (kind, None) => return Err(CliError::NoLink { kind: kind.to_string() }),
            }
        }
        Command::Experiment(args) => run_experiment(args)?,
        Command::Study(args) => run_study(args)?,
        Command::Bench(args) => crate::bench::run_with(
            &args.out,
            &crate::bench::BenchOptions {
                quick: args.quick,
                full: args.full,
                parts: args.only.unwrap_or_default(),
            },
        )?,
        Command::Recover(args) => recover(&args)?,
        Command::Report(args) => {
            for path in crate::report::run(&args.dir)? {
                println!("{}", path.display());
            }
        }
        Command::Reference(args) => {
            for path in crate::reference::write(&args.out)? {
                println!("{}", path.display());
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs a role process. If its supervisor dies, it finishes as at the run's end, and the last
/// role to go cleans up after the run. Its error, if it fails, is the last line of its log.
/// A role stopped by a full disk exits with [`acrl_shared::storage::NO_SPACE_EXIT`]: the
/// supervisor then stops the run rather than restart it.
fn run_role(role: Role, a: &RoleArgs) -> ExitCode {
    crate::logging::init_role(role.name());
    match join_and_run(role, a) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            if e.no_space().is_some() {
                ExitCode::from(acrl_shared::storage::NO_SPACE_EXIT)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

/// The relay to a ROS 2 reward node, as a reward node of the run on the role runtime.
fn run_ros2_reward(namespace: &str) -> ExitCode {
    crate::logging::init_role(Role::Reward.name());
    let served = acrl_node::runtime::serve(Role::Reward, |s| {
        Ok(acrl_bridge::reward::Ros2Reward::new(&s.cfg, s.generation, namespace))
    });
    match served {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::FAILURE
        }
    }
}

fn join_and_run(role: Role, a: &RoleArgs) -> Result<(), crate::pipeline::runtime::RoleError> {
    use crate::pipeline::runtime::RoleError;
    orphan::watch_supervisor().map_err(|e| RoleError::Usage(format!("the {} process: {e}", role.name())))?;
    // The role's node is gone once it returns: only then can an orphan clean up after the run.
    let outcome = roles::run(role, &a.run, &a.options());
    crate::pipeline::rt::leave();
    if orphan::orphaned() {
        orphan::clean_up_after_the_run();
    } else {
        // A role that could not join (no such run) leaves a domain without a node.
        crate::pipeline::ipc::remove_idle_iceoryx2_files();
    }
    outcome
}

/// `acrl recover FILE [--out OUT]`: says what it kept and what it left out.
fn recover(a: &RecoverArgs) -> Result<(), CliError> {
    use crate::record::segment;
    use acrl_shared::storage::format_bytes;
    let file = &a.file;
    if segment::summary(file)?.is_some() {
        match &a.out {
            Some(out) => {
                std::fs::copy(file, out).map_err(|source| CliError::Copy {
                    from: file.clone(),
                    to: out.clone(),
                    source,
                })?;
                println!("{}: already finished; copied to {}", file.display(), out.display());
            }
            None => println!("{}: already finished; nothing to do", file.display()),
        }
        return Ok(());
    }
    let out = a.out.as_deref().unwrap_or(file);
    let r = segment::recover(file, out)?;
    let why = r.stopped.as_deref().map_or(String::new(), |w| format!(" ({w})"));
    println!(
        "{}: kept {} messages in {} complete chunks ({}); left out the last {}{why}",
        out.display(),
        r.messages,
        r.chunks,
        format_bytes(r.kept_bytes),
        format_bytes(r.lost_bytes),
    );
    Ok(())
}

fn run_swap(a: SwapArgs) -> Result<(), CliError> {
    use crate::pipeline::control;
    let resp = match a.what.as_str() {
        "reward" => match parse_reward(&a.source)? {
            RewardArg::BuiltIn(source) => control::swap_reward(&a.run, source)?,
            RewardArg::Exec(command) => {
                control::swap_to_command(&a.run, ControlRequest::SWAP_REWARD, &command)?
            }
        },
        "feedback" => match parse_human(&a.source)? {
            HumanArg::BuiltIn(h) => control::swap_feedback(&a.run, h)?,
            HumanArg::Exec(command) => {
                control::swap_to_command(&a.run, ControlRequest::SWAP_FEEDBACK, &command)?
            }
        },
        w => return Err(CliError::SwapWhat { what: w.to_string() }),
    };
    if resp.ok == 0 {
        return Err(CliError::SwapRefused { message: resp.message().to_string() });
    }
    println!("{}", resp.message());
    Ok(())
}

impl RunArgs {
    /// The flags' values for the configuration, and the commands of an `exec:` reward source
    /// and teacher, which the configuration does not hold.
    fn flags(&self) -> (Flags, Option<String>, Option<String>) {
        let (reward, reward_command) = match &self.reward {
            Some(RewardArg::BuiltIn(r)) => (Some(*r), None),
            Some(RewardArg::Exec(c)) => (None, Some(c.clone())),
            None => (None, None),
        };
        let (human, feedback_command) = match &self.human {
            Some(HumanArg::BuiltIn(h)) => (Some(*h), None),
            // A teacher of the user's takes the simulated teacher's place in the protocol.
            Some(HumanArg::Exec(c)) => (Some(HumanSource::Teacher), Some(c.clone())),
            None => (None, None),
        };
        let flags = Flags {
            mode: self.mode,
            rate_hz: self.rate,
            steps: self.steps,
            seed: self.seed,
            reward,
            human,
            arm: self.arm.clone(),
            emg: self.emg.clone(),
            live: self.live,
            bridge: self.zenoh.is_some(),
            // The configuration holds the path as text, as config.toml writes it; a name that
            // is not UTF-8 is taken as shown rather than left unwritable.
            zenoh_config: self
                .zenoh
                .as_ref()
                .and_then(|file| file.as_ref())
                .map(|f| f.display().to_string().into()),
        };
        (flags, reward_command, feedback_command)
    }
}

fn run_pipeline(args: RunArgs) -> Result<ExitCode, CliError> {
    let (flags, reward_command, feedback_command) = args.flags();
    let cfg = args.config.load(&[], &flags)?;
    // A missing device is an error now, not in a role's log once the run has started.
    crate::devices::preflight(&cfg)?;
    if let Some(addr) = cfg.record.live {
        if args.no_record {
            return Err(CliError::LiveWithoutRecord);
        }
        crate::pipeline::live::check_free(addr)?;
    }
    let name = args.name.unwrap_or_else(|| {
        let secs =
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
        format!("acrl-{secs}")
    });
    let out = args.out.unwrap_or_else(|| PathBuf::from("runs").join(&name));
    eprintln!(
        "acrl run {name}: {} {} steps, reward {}, human {}, seed {} -> {}",
        cfg.run.mode.name(),
        cfg.run.steps,
        reward_command.as_ref().map_or(cfg.run.reward.to_string(), |c| format!("exec:{c}")),
        cfg.run.human.name(),
        cfg.run.seed,
        out.display()
    );
    if cfg.devices.arm != ArmBackend::Sim || cfg.devices.emg != EmgBackend::Sim {
        eprintln!("acrl run {name}: arm {}, emg {}", cfg.devices.arm, cfg.devices.emg);
    }
    if let Some(addr) = cfg.record.live {
        eprintln!("acrl run {name}: live at ws://{addr} (in Foxglove: Open connection)");
    }
    let plan = supervisor::RunPlan {
        cfg,
        name,
        out: out.clone(),
        progress: !args.quiet,
        record: !args.no_record,
        fresh: args.fresh,
        reward_command,
        feedback_command,
    };
    let s = supervisor::run(&plan)?;
    print!("{}", summary::table(&s));
    let f = |v: Option<f64>| v.unwrap_or(f64::NAN);
    println!(
        "MAE all {:.4}  last 10k {:.4}  last 5k {:.4}   {:.0} steps/s   learner {}",
        f(s.mae_all),
        f(s.mae_last10k),
        f(s.mae_last5k),
        f(s.steps_per_second),
        s.learner_digest.as_deref().unwrap_or("-")
    );
    let interrupted = s.interrupted;
    if interrupted {
        eprintln!("acrl run: interrupted; partial results");
    }
    eprintln!("wrote {}", summary::summary_path(&out).display());
    if let Some(fault) = s.device_fault {
        return Err(CliError::DeviceLost { tick: s.device_lost_at_tick, fault });
    }
    Ok(if interrupted { interrupted_code() } else { ExitCode::SUCCESS })
}

/// The flags of `--steps` and `--seed`, where given.
fn steps_and_seed(steps: Option<u64>, seed: Option<u64>) -> Flags {
    Flags { steps, seed, ..Flags::default() }
}

fn run_study(args: StudyArgs) -> Result<(), CliError> {
    use crate::study::{self, StudyPlan, analysis::StudyReport, output, sweep};
    let layout = if args.each { sweep::Layout::Each } else { sweep::Layout::Grid };
    // Every point's configuration is loaded, and so checked, before anything runs.
    let points = sweep::points(&args.sweep, layout)?
        .into_iter()
        .map(|p| {
            // A point that sweeps run.steps or run.seed sets its own: it wins over the flag.
            let flags = steps_and_seed(
                args.steps.filter(|_| p.value("run.steps").is_none()),
                args.seed.filter(|_| p.value("run.seed").is_none()),
            );
            match args.config.load(&p.overrides(), &flags) {
                Ok(cfg) => Ok((p, cfg)),
                Err(source) => Err(CliError::SweepPoint { point: p, source }),
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    let cfg = &points[0].1;
    let conditions = if args.conditions.is_empty() {
        args.design.conditions()
    } else {
        args.conditions.iter().map(|n| study::design::variant(n)).collect::<Result<_, _>>()?
    };
    let plan = StudyPlan {
        design: args.design,
        conditions,
        trials: args.trials,
        blocks: args.blocks,
        steps: cfg.run.steps,
        seed: cfg.run.seed,
        jobs: args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        progress: !args.quiet,
    };
    plan.validate()?;
    study::check(&points, &plan)?;
    eprintln!("{}", output::describe(&plan, points.len()));
    let started = std::time::Instant::now();
    let trials = study::run(&points, &plan)?;
    let report = StudyReport::new(&plan, &trials);
    let elapsed = started.elapsed();
    let written = output::write(&args.out, &report, &trials)?;
    print!("{}", output::markdown(&report));
    let runs = trials.iter().map(|p| p.trials.len()).sum::<usize>();
    eprintln!("{runs} trials in {:.2} s", elapsed.as_secs_f64());
    for path in written {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

fn run_experiment(args: ExperimentArgs) -> Result<(), CliError> {
    let cfg = args.config.load(&[], &steps_and_seed(args.steps, args.seed))?;
    if args.trials == 0 {
        return Err(CliError::NoTrials);
    }
    if args.conditions.is_empty() {
        return Err(CliError::NoConditions);
    }
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let plan = ExperimentPlan {
        conditions: args.conditions,
        trials: args.trials,
        steps: cfg.run.steps,
        seed: cfg.run.seed,
        jobs,
        progress: !args.quiet,
    };
    eprintln!(
        "acrl experiment: {} condition(s) x {} trial(s) x {} steps, seeds {}..{}, {} worker(s)",
        plan.conditions.len(),
        plan.trials,
        plan.steps,
        plan.seed,
        plan.seed + plan.trials - 1,
        plan.jobs
    );
    let started = std::time::Instant::now();
    let (results, figure2) = experiment::run(&cfg, &plan);
    let elapsed = started.elapsed();
    let written = experiment::write(&args.out, &results, &figure2, &cfg)?;
    print!("{}", results.table());
    let total = plan.conditions.len() as u64 * plan.trials * plan.steps;
    eprintln!(
        "{} steps in {:.2} s ({:.0} steps/s)",
        total,
        elapsed.as_secs_f64(),
        total as f64 / elapsed.as_secs_f64()
    );
    for path in written {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_args(argv: &[&str]) -> RunArgs {
        let argv = ["acrl", "run"].iter().chain(argv);
        let Command::Run(args) = Cli::try_parse_from(argv).unwrap().command else { panic!("not a run") };
        args
    }

    fn load(argv: &[&str]) -> Result<Config, CliError> {
        let args = run_args(argv);
        Ok(args.config.load(&[], &args.flags().0)?)
    }

    #[test]
    fn a_flag_wins_over_set_and_a_bad_one_is_refused_naming_its_key() {
        let cfg = load(&["--set", "run.steps=5", "--steps", "7", "--rate", "100"]).unwrap();
        assert_eq!((cfg.run.steps, cfg.run.rate_hz), (7, 100.0));
        let e = load(&["--rate", "0"]).unwrap_err();
        assert_eq!(e.to_string(), "invalid configuration: --set: run.rate_hz: 0 must be > 0");
        let e = load(&["--set", "run.seed=1", "--steps", "0"]).unwrap_err();
        assert_eq!(e.to_string(), "invalid configuration: --set: run.steps: 0 must be > 0");
    }

    #[test]
    fn an_exec_source_keeps_its_command_out_of_the_configuration() {
        let (flags, reward, feedback) =
            run_args(&["--reward", "exec:./r", "--human", "exec:./t", "--zenoh"]).flags();
        assert_eq!((reward.as_deref(), feedback.as_deref()), (Some("./r"), Some("./t")));
        assert_eq!((flags.reward, flags.human), (None, Some(HumanSource::Teacher)));
        assert!(flags.bridge && flags.zenoh_config.is_none());
        let e = parse_human("exec: ").unwrap_err();
        assert_eq!(e.to_string(), "exec: needs a command, e.g. exec:'python3 my_teacher.py'");
        let e = parse_reward("fixd").unwrap_err();
        assert!(e.to_string().ends_with("fixed+human), exec:COMMAND or ros2[:NAMESPACE]"), "{e}");
    }

    #[test]
    fn a_ros2_reward_is_this_programs_relay_on_a_valid_namespace() {
        let relay = |s| match parse_reward(s) {
            Ok(RewardArg::Exec(c)) => c,
            other => panic!("{s}: {other:?}"),
        };
        assert!(relay("ros2").ends_with("' ros2-reward /acrl_reward"), "{}", relay("ros2"));
        assert!(relay("ros2:/lab/shaping/").ends_with(" ros2-reward /lab/shaping"));
        for bad in ["ros2:shaping", "ros2:/1st", "ros2:/a b", "ros2:/a;rm", "ros2://"] {
            let e = parse_reward(bad).unwrap_err().to_string();
            assert!(e.contains("a namespace is '/' and names"), "{bad}: {e}");
        }
    }

    #[test]
    fn the_messages_read_as_before() {
        let lost = CliError::DeviceLost { tick: Some(40), fault: "servo id 1 gone".into() };
        assert_eq!(lost.to_string(), "device lost at tick 40, the arm held from then on: servo id 1 gone");
        let lost = CliError::DeviceLost { tick: None, fault: "gone".into() };
        assert_eq!(lost.to_string(), "device lost, the arm held from then on: gone");
        assert!(CliError::LiveWithoutRecord.to_string().ends_with("drop --no-record"));
    }
}
