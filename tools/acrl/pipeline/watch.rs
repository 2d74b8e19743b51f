//! `acrl watch --run NAME`: the keyboard feedback's dashboard, read-only, for any running run,
//! from another terminal. The watcher sends nothing, and it reads only services that cannot
//! hold the loop up: the lossy copies of the joint states, actions and rewards (see
//! `ipc::WATCHED`: the topics themselves make a publisher wait for a full subscriber) and the
//! roles' status, both of which overwrite what it has not taken. So the run never waits for
//! it, not even when it is stopped or its terminal stalls. It leaves on `q`, Esc or Ctrl-C, or
//! when the run ends, and says which; the run goes on undisturbed.

use super::control::CLI_NODE_PREFIX;
use super::ipc::{self, Ipc, Reader};
use super::runtime::session::run_config;
use super::runtime::wait::termination_requested;
use super::{ops, orphan};
use crate::dashboard::terminal::TerminalError;
use crate::dashboard::{Chrome, DashboardState, TerminalGuard, is_tty, keys::leaves_watch, render};
use acrl_shared::clock::now_ns;
use acrl_shared::messages::{Action, JointState, Reward, RoleStatus};
use acrl_shared::services::{RunNameError, Topic, check_run_name};
use crossterm::event::{self, Event, KeyCode, KeyEventKind};
use iceoryx2::prelude::ZeroCopySend;
use rustix::event::{PollFd, PollFlags, Timespec, poll};
use rustix::fd::OwnedFd;
use rustix::process::{Pid, PidfdFlags, pidfd_open};
use std::fmt::Debug;
use std::time::{Duration, Instant};

/// Time between frames: 20 Hz, also how often the copies are read.
const FRAME: Duration = Duration::from_millis(50);
/// The roles' status held unread: their announcements come at most ten a second each.
const STATUS_BUFFER: usize = 256;

/// How the watching ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum End {
    /// `q`, Esc or Ctrl-C.
    Left,
    /// The run ended: the arm's closing joint state, or `acrl run` exited.
    RunEnded,
    /// SIGINT or SIGTERM from outside.
    Terminated,
}

/// Why `acrl watch` cannot show a run, or stopped showing it.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// A run name that no run can have.
    #[error(transparent)]
    BadName(#[from] RunNameError),
    /// No such run.
    #[error(transparent)]
    Run(#[from] ops::RunOpError),
    /// No terminal to draw in.
    #[error(
        "acrl watch draws a dashboard and needs a terminal (stdin and stdout are not both \
         one); `acrl status --run {run}` prints the run's state once"
    )]
    NoTerminal {
        /// The run.
        run: String,
    },
    /// The run ended between finding it and watching it.
    #[error("run '{run}' (pid {pid}) has just ended")]
    JustEnded {
        /// The run.
        run: String,
        /// Its supervisor.
        pid: u32,
    },
    /// The run's services or its configuration could not be opened.
    #[error(transparent)]
    Ipc(#[from] ipc::IpcError),
    /// The run's configuration could not be read.
    #[error(transparent)]
    Config(#[from] super::runtime::RoleError),
    /// The terminal could not be taken over or given back.
    #[error(transparent)]
    Terminal(#[from] TerminalError),
    /// A run on another host could not be watched.
    #[error(transparent)]
    Remote(#[from] acrl_bridge::mirror::WatchError),
    /// A step of drawing or reading keys that failed.
    #[error("{what}: {source}")]
    Screen {
        /// What failed.
        what: &'static str,
        /// Why.
        source: std::io::Error,
    },
}

/// What the watcher reads.
struct Feed {
    joints: Reader<JointState>,
    actions: Reader<Action>,
    rewards: Reader<Reward>,
    status: Reader<RoleStatus>,
}

/// Takes in everything pending on `reader`.
fn drain<T: Debug + Copy + ZeroCopySend>(
    reader: &Reader<T>,
    mut take: impl FnMut(&T),
) -> Result<(), ViewError> {
    while let Some(sample) = reader.receive()? {
        take(&sample);
    }
    Ok(())
}

impl Feed {
    fn open(ipc: &Ipc) -> Result<Self, ViewError> {
        Ok(Self {
            joints: ipc.watch_reader(Topic::JointState)?,
            actions: ipc.watch_reader(Topic::Action)?,
            rewards: ipc.watch_reader(Topic::Reward)?,
            // Lossy already: a full subscriber's oldest announcement goes.
            status: ipc.reader(Topic::Status, STATUS_BUFFER)?,
        })
    }

    fn drain(&self, state: &mut DashboardState) -> Result<(), ViewError> {
        drain(&self.joints, |s| state.on_joint_state(s))?;
        drain(&self.actions, |s| state.on_action(s))?;
        drain(&self.rewards, |s| state.on_reward(s))?;
        drain(&self.status, |s| state.on_status(s))
    }
}

/// Whether the process behind `pidfd` has exited.
fn exited(pidfd: &OwnedFd) -> bool {
    let mut fds = [PollFd::new(pidfd, PollFlags::IN)];
    poll(&mut fds, Some(&Timespec { tv_sec: 0, tv_nsec: 0 })).is_ok_and(|n| n > 0)
}

/// Watches run `run` in this terminal until the person leaves or the run ends; returns what
/// to tell them once the terminal is theirs again.
pub fn watch(run: &str) -> Result<String, ViewError> {
    ipc::init_logging();
    check_run_name(run)?;
    let pid = ops::supervisor_of(run)?;
    if !is_tty() {
        return Err(ViewError::NoTerminal { run: run.to_string() });
    }
    // Opened first: it tells of the end of that very process, even if its pid is reused.
    let supervisor = Pid::from_raw(pid as i32)
        .and_then(|p| pidfd_open(p, PidfdFlags::empty()).ok())
        .ok_or_else(|| ViewError::JustEnded { run: run.to_string(), pid })?;
    // A command line's node: it is no process of the run (a new run may take the name).
    let ipc = Ipc::new(run, &format!("{CLI_NODE_PREFIX}watch-{}", std::process::id()))?;
    let outcome = watch_with(&ipc, run, &supervisor);
    drop(ipc);
    if outcome.as_ref().is_ok_and(|(end, _)| *end == End::RunEnded) {
        // The run's own cleanup found this node alive and left the rest of its shared memory.
        orphan::clean_up_after_the_run();
    } else {
        ipc::remove_idle_iceoryx2_files();
    }
    let (end, tick) = outcome?;
    let tick = tick.map_or_else(|| "-".to_string(), |k| k.to_string());
    Ok(match end {
        End::Left => format!("acrl watch: left run {run} at tick {tick}; it goes on"),
        End::RunEnded => format!("acrl watch: run {run} has ended (last tick seen {tick})"),
        End::Terminated => format!("acrl watch: stopped watching run {run} at tick {tick}; it goes on"),
    })
}

/// The watching itself, on the node `ipc`: how it ended and the last tick seen.
fn watch_with(ipc: &Ipc, run: &str, supervisor: &OwnedFd) -> Result<(End, Option<u64>), ViewError> {
    let (_, _, cfg) = run_config(ipc)?;
    let feed = Feed::open(ipc)?;
    let mut state = DashboardState::new(&cfg, run);
    let chrome = Chrome::watch();
    // The first look installs iceoryx2's handler: from now on SIGINT and SIGTERM are requests.
    if termination_requested(ipc) {
        return Ok((End::Terminated, None));
    }
    let mut guard = TerminalGuard::enter()?;
    let end = loop {
        feed.drain(&mut state)?;
        state.refresh(now_ns());
        if state.numbers().ended || exited(supervisor) {
            break End::RunEnded;
        }
        if termination_requested(ipc) {
            break End::Terminated;
        }
        guard
            .terminal()
            .draw(|frame| render(frame, &state, &chrome))
            .map_err(|source| ViewError::Screen { what: "cannot draw the dashboard", source })?;
        if leave_key_within(FRAME, &mut state)? {
            break End::Left;
        }
    };
    drop(guard);
    Ok((end, state.numbers().tick))
}

/// Reads keys for `span`; whether one of them leaves. Tab shows the next joint.
pub(super) fn leave_key_within(span: Duration, state: &mut DashboardState) -> Result<bool, ViewError> {
    let keyboard = |source| ViewError::Screen { what: "cannot read the keyboard", source };
    let until = Instant::now() + span;
    loop {
        let left = until.saturating_duration_since(Instant::now());
        if left.is_zero() || !event::poll(left).map_err(keyboard)? {
            return Ok(false);
        }
        // A resize or another event: the next frame draws to the new size.
        if let Event::Key(key) = event::read().map_err(keyboard)? {
            if leaves_watch(&key) {
                return Ok(true);
            }
            if key.code == KeyCode::Tab && key.kind == KeyEventKind::Press {
                state.select_next_joint();
            }
        }
    }
}
