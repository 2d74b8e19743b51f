//! `acrl run`: the supervisor. It prepares the run folder, starts every role as a separate OS
//! process of this executable, restarts a role that dies (by its restart policy, with backoff,
//! cleaning up the dead process's shared memory first), swaps the reward or feedback source on
//! request (`acrl swap`), answers `acrl status`, shows progress, stops everything at the end
//! or on Ctrl-C, writes `summary.json` and leaves nothing behind in shared memory.

use super::control::CLI_NODE_PREFIX;
use super::ipc::{self, Ipc, Outbox, Svc};
use super::orphan::SUPERVISOR_PID_VAR;
use super::runtime::state::{generations, state_dir};
use super::runtime::wait::{asked_to_stop, termination_requested, waitset};
use super::summary::{self, Process};
use crate::record::segment;
use acrl_reward::RewardSource;
use acrl_shared::clock::now_ns;
use acrl_shared::config::RestartPolicy;
use acrl_shared::messages::{
    ControlRequest, ControlResponse, EXTERNAL_SOURCE, Header, MAX_PROCESSES, ProcessRow, Recorded,
    RoleStatus, RunInfo, Sources,
};
use acrl_shared::services::{
    EXEC_PREFIX, GENERATION_VAR, ROLE_VAR, RUN_VAR, Role, Topic, check_run_name, service_name,
};
use acrl_shared::storage::{self, NO_SPACE_EXIT};
use acrl_shared::{Config, HumanSource, Mode};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::server::Server;
use iceoryx2::prelude::*;
use indicatif::{ProgressBar, ProgressStyle};
use rustix::process::Signal;
use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicI32, Ordering};
use std::time::{Duration, Instant};
use tracing::{debug, info, warn};

mod error;
mod folder;
mod restart;
mod swap;

pub use error::SupervisorError;

use folder::{check_folder, prepare_folder};

/// What `acrl run` was asked to do.
pub struct RunPlan {
    /// The resolved configuration.
    pub cfg: Config,
    /// The run's name (its services live under `acrl/<name>/`).
    pub name: String,
    /// The run folder.
    pub out: PathBuf,
    /// Show a progress bar.
    pub progress: bool,
    /// Record the run into `recording.mcap`.
    pub record: bool,
    /// Forget the state of an earlier run in the same folder instead of resuming from it.
    pub fresh: bool,
    /// The reward source is a process of the user's: this command (run by `sh -c`).
    pub reward_command: Option<String>,
    /// The human feedback comes from a teacher of the user's: this command.
    pub feedback_command: Option<String>,
}

/// How long roles get to open their ports and say they are ready.
const READY_TIMEOUT: Duration = Duration::from_secs(20);
/// How long roles get to finish after SIGTERM before they are killed.
const FINISH_TIMEOUT: Duration = Duration::from_secs(10);
/// How long a program of the user's may say nothing while it runs before it is reported as
/// no longer answering.
const SILENCE_LIMIT: Duration = Duration::from_secs(10);
/// The supervisor's own pace: reaping children, progress, control requests.
const SUPERVISOR_PERIOD: Duration = Duration::from_millis(20);

/// One started role process.
struct Proc {
    role: Role,
    generation: u32,
    /// The source it was started for (reward, feedback), if not the run's.
    source: Option<String>,
    child: Child,
    exit: Option<ExitStatus>,
    ready: bool,
    finished: bool,
    /// Being replaced by a newer generation: its exit is expected.
    retiring: bool,
    tick: u64,
    /// The tick it said it finished at: before the run's last, it was stopped (a stray
    /// SIGTERM) rather than done.
    finished_at: u64,
    /// When it last announced anything.
    heard_at: Instant,
    /// It was reported as silent (a program of the user's that stopped answering).
    reported_silent: bool,
}

impl Proc {
    /// Whether it runs a program of the user's (`exec:`).
    fn users(&self) -> bool {
        self.source.as_deref().is_some_and(|s| s.starts_with(EXEC_PREFIX))
    }
}

/// What the supervisor keeps per role across its processes.
#[derive(Default)]
struct Slot {
    restarts: u32,
    next_generation: u32,
    /// Restarts since the role was last ready: the backoff doubles with each.
    failing: u32,
    restart_at: Option<Instant>,
    /// The source the role's processes are started for.
    source: Option<String>,
    /// The role was stopped on purpose (feedback swapped to none or keyboard).
    stopped: bool,
    last_pid: u32,
    /// The last failure (exit status and last log line), how many times in a row it came, and
    /// the tick the role had reached then: progress beyond it ends the row.
    last_failure: Option<String>,
    same_failures: u32,
    failed_at_tick: u64,
}

impl Slot {
    /// A role's slot whose first process follows the generations of earlier runs into the same
    /// folder: a run that resumes starts each role above the newest generation that saved a
    /// state, which holds the role's newest state (restarts of the earlier run saved theirs
    /// under higher generations than its first process's).
    fn after_earlier_runs(dir: &Path, role: Role) -> Self {
        let next_generation = generations(dir, role.name()).first().map_or(0, |g| g + 1);
        Self { next_generation, ..Self::default() }
    }
}

/// Runs the whole pipeline and returns the summary it wrote.
pub fn run(plan: &RunPlan) -> Result<summary::RunSummary, SupervisorError> {
    crate::logging::init("supervisor");
    ipc::init_logging();
    ipc::config()?;
    record_stop_signal()?;
    let name = plan.name.as_str();
    check_run_name(name)?;
    if person_at_terminal(plan.cfg.run.human, &plan.cfg) {
        if plan.cfg.run.mode == Mode::Lockstep {
            return Err(SupervisorError::KeyboardLockstep);
        }
        if !crate::dashboard::is_tty() {
            return Err(SupervisorError::NoTty);
        }
    }
    // Leftovers of a killed earlier run are removed before anything else.
    let cleaned = ipc::cleanup_dead_nodes();
    if cleaned > 0 {
        info!("removed the shared memory of {cleaned} dead iceoryx2 node(s) of an earlier run");
    }
    // A command line asking about the run (`acrl status`, `acrl swap`) has a node of its own
    // under the run's name for a moment: it is no run.
    let mut live = ipc::live_nodes(&format!("acrl/{name}/"));
    live.retain(|(node, _)| !node.starts_with(&format!("acrl/{name}/{CLI_NODE_PREFIX}")));
    if !live.is_empty() {
        let nodes = live.iter().map(|(n, p)| format!("{n} (pid {p})")).collect();
        return Err(SupervisorError::AlreadyRunning { run: name.to_string(), nodes });
    }
    check_folder(&plan.out, &plan.cfg, plan.record)?;
    prepare_folder(&plan.out, &plan.cfg, plan.fresh)?;
    let dir = std::fs::canonicalize(&plan.out)
        .map_err(|source| SupervisorError::RunFolder { path: plan.out.clone(), source })?;

    let outcome = Supervisor::new(plan, &dir).and_then(|mut s| s.supervise());
    // Whatever happened, nothing of this run stays in shared memory: the same cleanup as the
    // last of a dead supervisor's roles does, which waits for what is still settling.
    super::orphan::clean_up_after_the_run();
    let (processes, interrupted) = outcome?;
    let recording = summary::recording(&dir)?;
    let summary = summary::compose(&plan.cfg, name, &dir, &processes, interrupted, recording)?;
    let path = summary::summary_path(&dir);
    super::results::write_json(&path, &summary)?;
    Ok(summary)
}

/// The signal (SIGINT, SIGTERM) that asked this run to stop, once one has.
static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);

/// The signal that asked the run to stop, if one did: a shell expects `acrl run` to exit with
/// 128 plus its number.
pub fn stop_signal() -> Option<i32> {
    Some(STOP_SIGNAL.load(Ordering::Relaxed)).filter(|s| *s != 0)
}

/// Notes which of SIGINT and SIGTERM arrives; iceoryx2's handler, which stops the run, tells
/// only that one did. Installed after iceoryx2's, which it then calls.
/// Whether the human feedback `human` is a person at this terminal: the keyboard's process
/// gets it, unless the run takes a person's presses from ROS 2 (`bridge.feedback`).
fn person_at_terminal(human: HumanSource, cfg: &Config) -> bool {
    human == HumanSource::Keyboard && !cfg.bridge.takes_presses()
}

fn record_stop_signal() -> Result<(), SupervisorError> {
    super::orphan::take_termination_requests()?;
    for sig in [Signal::INT, Signal::TERM] {
        let number = sig.as_raw();
        // SAFETY: the action only stores to an atomic, which is async-signal-safe.
        unsafe {
            signal_hook_registry::register(number, move || STOP_SIGNAL.store(number, Ordering::Relaxed))
        }
        .map_err(|source| SupervisorError::StopSignal { signal: sig, source })?;
    }
    Ok(())
}

/// The message of the last line of `role`'s log (without its stamp), or the line itself.
fn last_message(dir: &Path, role: Role) -> String {
    let tail = log_tail(dir, role);
    let line = tail.lines().last().unwrap_or("");
    crate::logging::parse_line(line).map_or_else(|| line.to_string(), |l| l.message)
}

fn log_tail(dir: &Path, role: Role) -> String {
    let text =
        std::fs::read_to_string(dir.join("logs").join(format!("{}.log", role.name()))).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(5)..].join("\n")
}

/// The code of the reward source a process is started for (`None`: the run's configuration).
fn source_code(plan: &RunPlan, source: Option<&str>) -> u32 {
    match source {
        Some(s) if s.starts_with(EXEC_PREFIX) => EXTERNAL_SOURCE,
        Some(s) => s.parse::<RewardSource>().unwrap_or(plan.cfg.run.reward).code().into(),
        None => plan.cfg.run.reward.code().into(),
    }
}

/// The process of a role that runs the user's `command`: through `sh -c`, replaced by the
/// command itself (so the supervisor's signals reach it), told its run, role and generation,
/// and sent SIGTERM if the supervisor dies, as the built-in roles ask for themselves.
fn users_process(command: &str, role: Role, run: &str, generation: u32) -> Command {
    use std::os::unix::process::CommandExt;
    let mut cmd = Command::new("/bin/sh");
    cmd.args(["-c", &format!("exec {command}")])
        .env(RUN_VAR, run)
        .env(ROLE_VAR, role.name())
        .env(GENERATION_VAR, generation.to_string());
    // SAFETY: between fork and exec the closure makes one system call and allocates nothing.
    unsafe {
        cmd.pre_exec(|| {
            rustix::process::set_parent_process_death_signal(Some(Signal::TERM)).map_err(std::io::Error::from)
        });
    }
    cmd
}

fn kill(p: &Proc, sig: rustix::process::Signal) {
    if p.exit.is_none()
        && let Some(pid) = rustix::process::Pid::from_raw(p.child.id() as i32)
    {
        let _ = rustix::process::kill_process(pid, sig);
    }
}

/// The supervisor of one run.
struct Supervisor<'a> {
    plan: &'a RunPlan,
    dir: &'a Path,
    ipc: Ipc,
    info_out: Outbox<RunInfo>,
    sources_out: Outbox<Sources>,
    /// The arm's word that there is no recorder to wait for (see [`Recorded`]).
    recorded_out: Outbox<Recorded>,
    refresh: Notifier<Svc>,
    server: Server<Svc, ControlRequest, (), ControlResponse, ()>,
    procs: Vec<Proc>,
    slots: BTreeMap<Role, Slot>,
    /// The active reward source's code ([`RewardSource::code`] or [`EXTERNAL_SOURCE`]).
    reward_code: u32,
    human: HumanSource,
    reward_generation: u32,
    feedback_generation: u32,
    tick: u64,
    sources_seq: u64,
}

impl<'a> Supervisor<'a> {
    fn new(plan: &'a RunPlan, dir: &'a Path) -> Result<Self, SupervisorError> {
        let name = plan.name.as_str();
        let ipc = Ipc::new(name, "supervisor")?;
        let info = RunInfo::new(dir, now_ns(), std::process::id())
            .ok_or_else(|| SupervisorError::PathTooLong { path: dir.to_path_buf() })?;
        let info_out = ipc.outbox::<RunInfo>(Topic::Info)?;
        info_out.send(info)?;
        let sources_out = ipc.outbox::<Sources>(Topic::Sources)?;
        let recorded_out = ipc.outbox::<Recorded>(Topic::Recorded)?;
        if !plan.record {
            let now = now_ns();
            recorded_out.send(Recorded { header: Header::new(Recorded::UNRECORDED, now, now) })?;
        }
        let refresh = ipc.event_notifier(Topic::Refresh)?;
        let control = service_name(name, Topic::Control);
        let server = ipc
            .node()
            .service_builder(&ServiceName::new(&control).map_err(|e| SupervisorError::ControlName {
                service: control.clone(),
                detail: format!("{e:?}"),
            })?)
            .request_response::<ControlRequest, ControlResponse>()
            .open_or_create()
            .map_err(|e| SupervisorError::ControlCreate {
                service: control.clone(),
                detail: format!("{e:?}"),
            })?
            .server_builder()
            .create()
            .map_err(|e| SupervisorError::ControlServe {
                service: control.clone(),
                detail: format!("{e:?}"),
            })?;
        let mut slots = BTreeMap::new();
        for role in Role::EVERY {
            let wanted = match role {
                Role::Feedback => match plan.cfg.run.human {
                    HumanSource::None => false,
                    HumanSource::Keyboard => person_at_terminal(HumanSource::Keyboard, &plan.cfg),
                    HumanSource::Teacher => true,
                },
                Role::Record => plan.record,
                Role::Bridge => plan.cfg.bridge.enabled,
                _ => true,
            };
            if wanted {
                slots.insert(role, Slot::after_earlier_runs(dir, role));
            }
        }
        let reward_source = plan.reward_command.as_ref().map(|c| format!("{EXEC_PREFIX}{c}"));
        let reward_code = source_code(plan, reward_source.as_deref());
        slots.get_mut(&Role::Reward).expect("the reward role").source = reward_source;
        if let (Some(command), Some(slot)) = (&plan.feedback_command, slots.get_mut(&Role::Feedback)) {
            slot.source = Some(format!("{EXEC_PREFIX}{command}"));
        }
        let mut me = Self {
            plan,
            dir,
            ipc,
            info_out,
            sources_out,
            recorded_out,
            refresh,
            server,
            procs: Vec::new(),
            slots,
            reward_code,
            human: plan.cfg.run.human,
            reward_generation: 0,
            feedback_generation: 0,
            tick: 0,
            sources_seq: 0,
        };
        me.announce_sources()?;
        Ok(me)
    }

    fn announce_sources(&mut self) -> Result<(), SupervisorError> {
        let now = now_ns();
        self.sources_seq += 1;
        self.sources_out.send(Sources {
            header: Header::new(self.sources_seq, now, now),
            reward_source: self.reward_code,
            reward_generation: self.reward_generation,
            human_source: self.human.code(),
            feedback_generation: self.feedback_generation,
        })?;
        Ok(())
    }

    /// Starts the next generation of `role`'s process.
    fn spawn(&mut self, role: Role) -> Result<(), SupervisorError> {
        let slot = self.slots.get_mut(&role).expect("a wanted role");
        let generation = slot.next_generation;
        slot.next_generation += 1;
        let source = slot.source.clone();
        let log_path = self.dir.join("logs").join(format!("{}.log", role.name()));
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log_path)
            .map_err(|source| SupervisorError::Log { path: log_path.clone(), source })?;
        let err =
            log.try_clone().map_err(|source| SupervisorError::Log { path: log_path.clone(), source })?;
        let mut cmd = match source.as_deref().and_then(|s| s.strip_prefix(EXEC_PREFIX)) {
            Some(command) => users_process(command, role, &self.plan.name, generation),
            None => {
                let exe = std::env::current_exe().map_err(SupervisorError::NoExecutable)?;
                let mut cmd = Command::new(exe);
                cmd.args([role.name(), "--run", &self.plan.name, "--generation", &generation.to_string()]);
                if let Some(s) = &source {
                    cmd.args(["--source", s]);
                }
                cmd
            }
        };
        // The role finishes as at the run's end if this process dies (see `orphan`).
        cmd.env(SUPERVISOR_PID_VAR, std::process::id().to_string());
        // The person's keyboard process gets this terminal; every other role a log file.
        let person = role == Role::Feedback && self.human == HumanSource::Keyboard && source.is_none();
        if person {
            cmd.args(["--source", "keyboard"]).stdin(Stdio::inherit()).stdout(Stdio::inherit());
        } else {
            cmd.stdin(Stdio::null()).stdout(log);
        }
        let child = cmd.stderr(err).spawn().map_err(|source| SupervisorError::Start { role, source })?;
        slot.last_pid = child.id();
        debug!(
            "started the {} process: pid {}, generation {generation}{}",
            role.name(),
            child.id(),
            source.as_deref().map_or(String::new(), |s| format!(", source {s}"))
        );
        self.procs.push(Proc {
            role,
            generation,
            source,
            child,
            exit: None,
            ready: false,
            finished: false,
            retiring: false,
            tick: 0,
            finished_at: 0,
            heard_at: Instant::now(),
            reported_silent: false,
        });
        Ok(())
    }

    /// The live (not retiring) process of `role`.
    fn current(&self, role: Role) -> Option<&Proc> {
        self.procs.iter().rev().find(|p| p.role == role && !p.retiring && p.exit.is_none())
    }

    /// Takes the roles' announcements.
    fn take_status(
        &mut self,
        status_in: &ipc::Inbox<RoleStatus>,
        bar: &ProgressBar,
    ) -> Result<(), SupervisorError> {
        while let Some(st) = status_in.receive()? {
            let Some(role) = Role::from_code(st.role) else { continue };
            let Some(p) = self.procs.iter_mut().find(|p| p.role == role && p.generation == st.generation)
            else {
                continue;
            };
            p.tick = p.tick.max(st.tick);
            p.heard_at = Instant::now();
            p.reported_silent = false;
            match st.state {
                RoleStatus::READY => {
                    // A restart, or a process swapped in for another source (its first
                    // generation, when the run started without that role); or the arm, the last
                    // to start, of a run that resumes from its state files: every role sent its
                    // last samples again before the arm subscribed.
                    let joins_running_loop = p.generation > 0 || p.source.is_some() || role == Role::Arm;
                    p.ready = true;
                    if let Some(slot) = self.slots.get_mut(&role) {
                        slot.failing = 0;
                    }
                    if joins_running_loop {
                        // Its new subscribers need the samples it missed: everybody offers
                        // their recent ones again.
                        let _ = self.refresh.notify();
                    }
                }
                RoleStatus::RUNNING => {
                    p.ready = true;
                    if let Some(slot) = self.slots.get_mut(&role)
                        && st.tick > slot.failed_at_tick
                    {
                        // Progress since the last failure: a new failure starts a new row.
                        slot.same_failures = 0;
                    }
                    if role == Role::Arm {
                        self.tick = st.tick;
                        bar.set_position(st.tick);
                    }
                    if role == Role::Reward {
                        self.complete_reward_swap(st.generation)?;
                    }
                }
                RoleStatus::FINISHED => {
                    p.finished = true;
                    p.finished_at = st.tick;
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Reports, once, each running program of the user's that has said nothing for
    /// [`SILENCE_LIMIT`]: the loop waits for it (lockstep) or goes on without it (realtime).
    fn report_silent(&mut self) {
        let realtime = self.plan.cfg.run.mode == Mode::Realtime;
        for p in self.procs.iter_mut() {
            let silent = p.users() && p.ready && !p.finished && !p.retiring && p.exit.is_none();
            if silent && !p.reported_silent && p.heard_at.elapsed() >= SILENCE_LIMIT {
                p.reported_silent = true;
                let meanwhile =
                    if realtime { "the loop goes on without it" } else { "the loop waits for it" };
                warn!(
                    "the {} process (pid {}, generation {}, {}) has not answered for {} s, \
                     since tick {}: {meanwhile}; kill it to have it restarted, or `acrl swap` to another source",
                    p.role.name(),
                    p.child.id(),
                    p.generation,
                    p.source.as_deref().unwrap_or(""),
                    SILENCE_LIMIT.as_secs(),
                    p.tick
                );
            }
        }
    }

    /// Whether the arm, the clock, has ended the run.
    fn run_ended(&self) -> bool {
        self.procs.iter().any(|p| p.role == Role::Arm && p.finished)
    }

    /// Every role has finished its work: the recorder has written its file, the others wait.
    fn all_finished(&self) -> bool {
        self.slots.iter().all(|(role, slot)| {
            slot.stopped
                || self.procs.iter().any(|p| {
                    p.role == *role && !p.retiring && (p.finished || p.exit.is_some_and(|e| e.success()))
                })
        })
    }

    /// Waits until the current processes of `roles` are ready; returns whether the run was
    /// asked to stop meanwhile. A process killed by a signal meanwhile is restarted by its
    /// policy, as it would be later in the run; one that exits by itself (a bad configuration,
    /// a missing device) ends the run with what it said.
    fn wait_ready(
        &mut self,
        roles: &[Role],
        status_in: &ipc::Inbox<RoleStatus>,
        ws: &WaitSet<Svc>,
        bar: &ProgressBar,
    ) -> Result<bool, SupervisorError> {
        // Each restart gives the roles the whole time again.
        let mut until = Instant::now() + READY_TIMEOUT;
        loop {
            let pending: Vec<&'static str> = roles
                .iter()
                .filter(|r| !self.current(**r).is_some_and(|p| p.ready))
                .map(|r| r.name())
                .collect();
            if pending.is_empty() {
                return Ok(false);
            }
            if Instant::now() > until {
                return Err(SupervisorError::NotReady { roles: pending });
            }
            self.info_out.refresh();
            self.recorded_out.refresh();
            let r = ws.wait_and_process_once(|_| {
                let _ = status_in.listener().try_wait(|_| {});
                CallbackProgression::Continue
            });
            if asked_to_stop(&r) {
                return Ok(true);
            }
            self.take_status(status_in, bar)?;
            let crashed = self.collect_exits();
            // Ctrl-C reaches every process of the terminal's group at once: a role that
            // stopped for it has not failed.
            if !crashed.is_empty() && termination_requested(&self.ipc) {
                return Ok(true);
            }
            if let Some((role, _, _)) =
                crashed.iter().find(|(_, status, _)| status.code() == Some(NO_SPACE_EXIT.into()))
            {
                return Err(self.no_space_message(*role));
            }
            if let Some((role, status, _)) = crashed.iter().find(|(_, status, _)| status.signal().is_none()) {
                return Err(SupervisorError::StartupExit {
                    role: *role,
                    status: *status,
                    log: log_tail(self.dir, *role),
                });
            }
            self.schedule_restarts(crashed)?;
            if self.restart_due()? > 0 {
                until = Instant::now() + READY_TIMEOUT;
            }
        }
    }

    /// Runs the pipeline to its end; returns the processes and whether it was interrupted.
    fn supervise(&mut self) -> Result<(Vec<Process>, bool), SupervisorError> {
        let status_in = self.ipc.inbox::<RoleStatus>(Topic::Status, 1024)?;
        let ws = waitset()?;
        let _status_guard = ws
            .attach_notification(status_in.listener())
            .map_err(|e| SupervisorError::Attach { detail: format!("{e:?}") })?;
        let _tick = ws
            .attach_interval(SUPERVISOR_PERIOD)
            .map_err(|e| SupervisorError::Attach { detail: format!("{e:?}") })?;
        let cfg = &self.plan.cfg;
        // The keyboard's dashboard has the terminal: no progress bar over it.
        let bar = if self.plan.progress && !person_at_terminal(self.human, cfg) {
            let bar = ProgressBar::new(cfg.run.steps);
            bar.set_style(
                ProgressStyle::with_template("{msg:>10} {bar:40} {pos}/{len} ticks  {per_sec}  eta {eta}")
                    .expect("a valid template"),
            );
            bar.set_message("starting");
            bar
        } else {
            ProgressBar::hidden()
        };
        let roles: Vec<Role> = self.slots.keys().copied().collect();
        let result = (|| -> Result<bool, SupervisorError> {
            // Consumers first, then the arm, which starts the clock.
            let others: Vec<Role> =
                Role::EVERY.into_iter().filter(|r| *r != Role::Arm && roles.contains(r)).collect();
            for &role in &others {
                self.spawn(role)?;
            }
            if self.wait_ready(&others, &status_in, &ws, &bar)? {
                return Ok(true);
            }
            self.spawn(Role::Arm)?;
            if self.wait_ready(&[Role::Arm], &status_in, &ws, &bar)? {
                return Ok(true);
            }
            bar.set_message(cfg.run.mode.name());
            loop {
                let r = ws.wait_and_process_once(|_| {
                    let _ = status_in.listener().try_wait(|_| {});
                    CallbackProgression::Continue
                });
                if asked_to_stop(&r) {
                    return Ok(true);
                }
                // A restarted or attached role reads the run info and the sources from the
                // history, which a publisher hands to new subscribers when it updates its
                // connections.
                self.info_out.refresh();
                self.sources_out.refresh();
                self.recorded_out.refresh();
                self.take_status(&status_in, &bar)?;
                // Roles that stopped for the same Ctrl-C are not restarted.
                if termination_requested(&self.ipc) {
                    return Ok(true);
                }
                self.reap()?;
                self.restart_due()?;
                self.serve_control()?;
                self.report_silent();
                if self.all_finished() {
                    return Ok(false);
                }
                if self.procs.iter().any(|p| p.finished) {
                    // Finishing: the roles that are done offer their last samples (the end
                    // mark) again on each period, for any subscriber that connected late.
                    let _ = self.refresh.notify();
                }
            }
        })();
        bar.finish_and_clear();

        // Shutdown: after the last tick every role has finished its work and waits to be let
        // go (so no publisher disappears before the recorder has taken its samples); on Ctrl-C
        // or a failure they are asked to stop. Either way SIGTERM, and SIGKILL if ignored.
        let interrupted = !matches!(result, Ok(false));
        for p in &self.procs {
            kill(p, rustix::process::Signal::TERM);
        }
        if !self.wait_exit(FINISH_TIMEOUT) {
            for p in &self.procs {
                kill(p, rustix::process::Signal::KILL);
            }
            self.wait_exit(FINISH_TIMEOUT);
        }
        let processes = self
            .slots
            .iter()
            .map(|(role, s)| Process {
                role: *role,
                pid: s.last_pid,
                restarts: s.restarts,
                generations: s.next_generation,
            })
            .collect();
        result?;
        Ok((processes, interrupted))
    }

    fn wait_exit(&mut self, timeout: Duration) -> bool {
        let until = Instant::now() + timeout;
        loop {
            for p in self.procs.iter_mut().filter(|p| p.exit.is_none()) {
                if let Ok(Some(status)) = p.child.try_wait() {
                    p.exit = Some(status);
                }
            }
            if self.procs.iter().all(|p| p.exit.is_some()) {
                return true;
            }
            if Instant::now() >= until {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}
