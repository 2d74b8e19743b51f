//! The `feedback` role with a person at the keyboard: reads key presses in raw mode and
//! sends each as a live press (due on the next tick, stamped with the press time) to the
//! reward process, while drawing the dashboard in the same terminal. The dashboard only reads
//! the loop's topics; it drains them on every frame, and draws on a thread of its own, so no
//! publisher ever waits for it, not even when the terminal stops taking output.
//!
//! When the person leaves (`q`), the run ends or `acrl swap` gives the feedback to another
//! source, the terminal is given back at once; the process stays a moment longer, until the
//! reward process and the recorder have taken its last presses (iceoryx2 hands nobody the
//! samples of a publisher that has gone).

use super::feedback::teacher_sequence;
use crate::dashboard::{
    Chrome, DashboardState, KeyAction, KeyBindings, TerminalGuard, is_tty, render, terminal,
};
use crate::pipeline::ipc::{self, Inbox, Ipc, Reader};
use crate::pipeline::results::KeyboardResults;
use crate::pipeline::runtime::presses::Presses;
use crate::pipeline::runtime::wait::termination_requested;
use crate::pipeline::runtime::{RoleError, Session};
use acrl_shared::clock::now_ns;
use acrl_shared::messages::{Action, HumanFeedback, JointState, Reward, RoleStatus, Sources};
use acrl_shared::services::{Role, Topic, node_name};

use acrl_shared::{HumanSource, Mode};
use crossterm::event::{self, Event};
use std::fmt::Debug;
use std::sync::mpsc::{SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The refusal without a terminal.
pub const NO_TTY: &str = "keyboard feedback needs a terminal; use --human teacher for the simulated teacher";
/// Time between frames: 20 Hz, also how often the topics are drained.
const FRAME: Duration = Duration::from_millis(50);
/// A subscriber's buffer. The data topics never overwrite (a full subscriber makes the
/// publisher wait, up to 500 ms), so the buffer must outlast the longest gap between two
/// drains. Keyboard feedback runs in realtime only, where a frame's gap holds a couple of
/// samples; the one long gap is the wait for the drawing thread's last frame when the person
/// leaves, which this outlasts by minutes at 33 Hz even on a terminal that has stopped taking
/// output. iceoryx2 caps it at the services' maximum.
const BUFFER: usize = 4096;
/// How long the process stays, at most, after the person left or the run ended, so that the
/// reward process and the recorder take its last presses.
const HAND_OVER_LIMIT: Duration = Duration::from_secs(5);
/// After the person leaves, the process stays until this many ticks sensed after the last
/// press have their reward: the first carries the press; the recorder, woken by the same
/// ticks, has the others to take it as well.
const HAND_OVER_TICKS: u64 = 3;

/// How the person left.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Exit {
    /// A quit key.
    Quit,
    /// Ctrl-C.
    Interrupt,
    /// The run ended (the arm's closing joint state).
    RunEnded,
    /// SIGTERM or SIGINT from outside.
    Terminated,
    /// `acrl swap` gave the run's feedback to another source (the simulated teacher, or none).
    SwappedOut(HumanSource),
}

impl Exit {
    fn name(self) -> &'static str {
        match self {
            Exit::Quit => "quit key",
            Exit::Interrupt => "ctrl-c",
            Exit::RunEnded => "run ended",
            Exit::Terminated => "terminated",
            Exit::SwappedOut(_) => "swapped out",
        }
    }
}

/// The topics the dashboard reads.
struct Watch {
    joints: Inbox<JointState>,
    actions: Inbox<Action>,
    rewards: Inbox<Reward>,
    status: Inbox<RoleStatus>,
}

/// Takes in everything pending on `inbox`.
fn drain<T: Debug + Copy + iceoryx2::prelude::ZeroCopySend>(
    inbox: &Inbox<T>,
    mut take: impl FnMut(&T),
) -> Result<(), RoleError> {
    // Nobody waits on these listeners; consuming their wake-ups keeps them from piling up.
    inbox.drain_events();
    while let Some(sample) = inbox.receive()? {
        take(&sample);
    }
    Ok(())
}

impl Watch {
    fn drain(&self, state: &mut DashboardState) -> Result<(), RoleError> {
        drain(&self.joints, |s| state.on_joint_state(s))?;
        drain(&self.actions, |s| state.on_action(s))?;
        drain(&self.rewards, |s| state.on_reward(s))?;
        drain(&self.status, |s| state.on_status(s))
    }
}

/// Draws the dashboard on its own thread, so that a terminal that stops reading (a stalled
/// ssh connection) blocks only the drawing: the main thread goes on draining the topics, and
/// the loop's publishers never wait for this process.
struct Painter {
    frames: SyncSender<()>,
    thread: JoinHandle<Result<u64, RoleError>>,
    started: Instant,
}

/// The frames the dashboard drew.
#[derive(Debug, Clone, Copy)]
struct Drawn {
    frames: u64,
    seconds: f64,
}

impl Painter {
    /// Takes over the terminal and starts drawing `state` on every frame asked for.
    fn start(state: Arc<Mutex<DashboardState>>, chrome: Chrome) -> Result<Self, RoleError> {
        let mut guard = TerminalGuard::enter()?;
        // One frame pending at most: while the last is still being drawn, a newer request
        // is dropped rather than queued.
        let (frames, asked) = sync_channel::<()>(1);
        let thread = std::thread::Builder::new()
            .name("dashboard".into())
            .spawn(move || {
                let mut drawn = 0u64;
                for () in asked {
                    // Given back already (the panic hook of another thread): hands off.
                    if !terminal::is_taken() {
                        break;
                    }
                    guard.terminal().draw(|frame| render(frame, &lock(&state), &chrome)).map_err(
                        |source| RoleError::Terminal { what: "cannot draw the dashboard", source },
                    )?;
                    drawn += 1;
                }
                // The guard drops here: the terminal is given back.
                Ok(drawn)
            })
            .map_err(|source| RoleError::Terminal { what: "cannot start the dashboard thread", source })?;
        Ok(Self { frames, thread, started: Instant::now() })
    }

    /// Asks for a frame; an error if the drawing thread has stopped.
    fn frame(&self) -> Result<(), RoleError> {
        match self.frames.try_send(()) {
            Ok(()) | Err(TrySendError::Full(())) => Ok(()),
            Err(TrySendError::Disconnected(())) => Err(RoleError::Dashboard("stopped drawing")),
        }
    }

    /// Stops drawing and waits until the terminal is given back; the frames drawn, or the
    /// drawing thread's error.
    fn stop(self) -> Result<Drawn, RoleError> {
        drop(self.frames);
        let seconds = self.started.elapsed().as_secs_f64();
        match self.thread.join() {
            Ok(result) => result.map(|frames| Drawn { frames, seconds }),
            Err(_) => Err(RoleError::Dashboard("thread panicked")),
        }
    }
}

/// The state, even if the drawing thread panicked while holding it (the counts stay valid).
fn lock(state: &Mutex<DashboardState>) -> MutexGuard<'_, DashboardState> {
    state.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Runs the keyboard feedback until the person leaves, the run ends or the process is asked
/// to stop; returns the tick after the last one seen.
pub fn run(ctx: &mut Session) -> Result<u64, RoleError> {
    let run = ctx.ipc.run().to_string();
    if !is_tty() {
        return Err(RoleError::Usage(format!(
            "{NO_TTY}; for a running pipeline: acrl swap --run {run} feedback teacher"
        )));
    }
    let cfg = ctx.cfg.clone();
    if cfg.run.mode == Mode::Lockstep {
        return Err(RoleError::Usage(format!(
            "run {run} is in lockstep, which a person cannot keep up with: keyboard feedback \
             needs a realtime run (acrl run --mode realtime)"
        )));
    }
    if cfg.bridge.takes_presses() {
        return Err(RoleError::Usage(format!(
            "run {run} takes its presses from ROS 2 (bridge.feedback): a keyboard's would mix \
             with them"
        )));
    }
    if let Some(pid) = feedback_process_staying(&ctx.ipc)? {
        return Err(RoleError::Usage(format!(
            "run {run} already has a feedback process (pid {pid}); to give its feedback from \
             this keyboard, hand it over first: acrl swap --run {run} feedback keyboard"
        )));
    }
    let bindings = KeyBindings::new(&cfg.feedback).map_err(|e| RoleError::Usage(e.to_string()))?;
    // After a simulated teacher: a generation above its (the reward process and the recorder
    // take the newest), so that no press is taken for one of its messages even where its last
    // state on disk is older than its last message; and the sequence above its messages.
    let teacher = teacher_sequence(ctx);
    ctx.generation = ctx.generation.max(teacher.map_or(0, |(g, _)| g + 1));
    let mut presser =
        Presses::open(ctx, ctx.generation, teacher.map_or(0, |(_, next)| next), HumanFeedback::KEYBOARD)?;
    let watch = Watch {
        joints: ctx.ipc.inbox(Topic::JointState, BUFFER)?,
        actions: ctx.ipc.inbox(Topic::Action, BUFFER)?,
        rewards: ctx.ipc.inbox(Topic::Reward, BUFFER)?,
        status: ctx.ipc.inbox(Topic::Status, BUFFER)?,
    };
    let state = Arc::new(Mutex::new(DashboardState::new(&cfg, ctx.ipc.run())));
    let mut swaps = SwapWatch::open(&ctx.ipc)?;
    swaps.swapped_to()?;
    ctx.announce(RoleStatus::READY, 0);

    let painter = Painter::start(Arc::clone(&state), Chrome::keyboard(&bindings))?;
    let outcome = (|| -> Result<Exit, RoleError> {
        loop {
            {
                let mut s = lock(&state);
                watch.drain(&mut s)?;
                if s.numbers().ended {
                    return Ok(Exit::RunEnded);
                }
                s.refresh(now_ns());
            }
            if termination_requested(&ctx.ipc) {
                return Ok(Exit::Terminated);
            }
            if let Some(to) = swaps.swapped_to()? {
                return Ok(Exit::SwappedOut(to));
            }
            painter.frame()?;
            // Keys until the next frame is due; a press goes out at once.
            let next_frame = Instant::now() + FRAME;
            loop {
                let left = next_frame.saturating_duration_since(Instant::now());
                if left.is_zero()
                    || !event::poll(left)
                        .map_err(|source| RoleError::Terminal { what: "cannot read the keyboard", source })?
                {
                    break;
                }
                let Event::Key(key) = event::read()
                    .map_err(|source| RoleError::Terminal { what: "cannot read the keyboard", source })?
                else {
                    // A resize or another event: the next frame redraws to the new size.
                    continue;
                };
                let action = bindings.action(&key);
                match action {
                    KeyAction::Quit => return Ok(Exit::Quit),
                    KeyAction::Interrupt => return Ok(Exit::Interrupt),
                    KeyAction::NextJoint => lock(&state).select_next_joint(),
                    _ => {
                        if let Some(value) = bindings.value(action) {
                            let joint = lock(&state).press_joint();
                            presser.press(value, joint, now_ns())?;
                            lock(&state).on_press(value);
                        }
                    }
                }
            }
        }
    })();
    // A drawing error is the cause of the main loop's "stopped drawing": it is reported.
    // (The topics wait meanwhile: their buffers outlast a terminal that takes its time.)
    let drawn = painter.stop()?;
    let exit = outcome?;
    if matches!(exit, Exit::Quit | Exit::RunEnded | Exit::SwappedOut(_)) {
        farewell(exit, &run, &lock(&state).numbers());
        hand_over(&watch, &state, &ctx.ipc, presser.last_sent_ns())?;
    }
    drop(watch);
    let s = lock(&state);
    let n = s.numbers();
    let results = KeyboardResults {
        presses_positive: n.presses_positive,
        presses_negative: n.presses_negative,
        last_tick: n.tick,
        exit: exit.name().to_string(),
        asked_ticks: n.asked_ticks,
        presses_asked: n.presses_asked,
        frames: drawn.frames,
        frames_per_second: drawn.frames as f64 / drawn.seconds.max(1e-9),
    };
    let written = ctx.write_results(s.ticks_seen(), &[], results);
    // Passed on whether or not the results could be written.
    match exit {
        Exit::Interrupt => interrupt_foreground(),
        Exit::Terminated => ask_to_stop_again(),
        Exit::Quit | Exit::RunEnded | Exit::SwappedOut(_) => {}
    }
    written.map(|()| n.tick.map_or(0, |k| k + 1))
}

/// Watches the supervisor's announcements of the run's sources for a swap of the feedback
/// away from the keyboard. A keyboard may give feedback to a run whose source is none (or the
/// teacher's, gone by hand); only a change of the source after it started sends it away.
struct SwapWatch {
    sources: Reader<Sources>,
    human: Option<HumanSource>,
}

impl SwapWatch {
    fn open(ipc: &Ipc) -> Result<Self, RoleError> {
        Ok(Self { sources: ipc.reader(Topic::Sources, 4)?, human: None })
    }

    /// The source the feedback was swapped to, if it was swapped away from the keyboard.
    fn swapped_to(&mut self) -> Result<Option<HumanSource>, RoleError> {
        let mut away = None;
        while let Some(s) = self.sources.receive()? {
            let Some(now) = HumanSource::from_code(s.human_source) else { continue };
            if self.human.is_some_and(|was| was != now) {
                away = (now != HumanSource::Keyboard).then_some(now);
            }
            self.human = Some(now);
        }
        Ok(away)
    }
}

/// How long a keyboard that the run's feedback was swapped to waits for the process it
/// replaces to leave: the swap's answer comes when the supervisor has asked it to go.
const HANDOVER_WAIT: std::time::Duration = std::time::Duration::from_secs(5);

/// Another feedback process of the run that stays (its process id): one that is still there
/// after [`HANDOVER_WAIT`] where the run's feedback is already the keyboard's (a swap), and
/// at once otherwise.
fn feedback_process_staying(ipc: &Ipc) -> Result<Option<u32>, RoleError> {
    let Some(pid) = other_feedback_process(ipc) else { return Ok(None) };
    let mut watch = SwapWatch::open(ipc)?;
    watch.swapped_to()?;
    if watch.human != Some(HumanSource::Keyboard) {
        return Ok(Some(pid));
    }
    let until = std::time::Instant::now() + HANDOVER_WAIT;
    while std::time::Instant::now() < until {
        let Some(_) = other_feedback_process(ipc) else { return Ok(None) };
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    Ok(other_feedback_process(ipc))
}

/// Another live feedback process of the run (the simulated teacher, or a keyboard in another
/// terminal): its process id.
fn other_feedback_process(ipc: &Ipc) -> Option<u32> {
    let name = node_name(ipc.run(), Role::Feedback.name());
    let me = std::process::id();
    ipc::live_nodes(&name).into_iter().find(|(n, pid)| *n == name && *pid != me).map(|(_, pid)| pid)
}

/// Tells the person, in the terminal just given back, what became of the run and the presses.
fn farewell(exit: Exit, run: &str, n: &crate::dashboard::state::Numbers) {
    let (pos, neg) = (n.presses_positive, n.presses_negative);
    let tick = n.tick.map_or_else(|| "-".to_string(), |k| k.to_string());
    match exit {
        Exit::Quit => println!(
            "acrl feedback: left at tick {tick} after {pos} positive and {neg} negative presses; \
             run {run} goes on\nacrl feedback: `acrl feedback --run {run} --keyboard` gives feedback again"
        ),
        Exit::RunEnded => println!(
            "acrl feedback: run {run} has ended at tick {tick}; {pos} positive and {neg} negative presses"
        ),
        Exit::SwappedOut(to) => {
            let to = match to {
                HumanSource::Teacher => "the simulated teacher gives its feedback",
                _ => "it takes no more human feedback",
            };
            println!(
                "acrl feedback: run {run} was swapped at tick {tick}: {to}\nacrl feedback: {pos} positive and \
                 {neg} negative presses from this keyboard\nacrl feedback: `acrl swap --run {run} feedback \
                 keyboard`, then `acrl feedback --run {run} --keyboard`, gives feedback again"
            )
        }
        Exit::Interrupt | Exit::Terminated => {}
    }
}

/// Stays until the reward process and the recorder have taken the presses sent (the last one
/// at `last_sent_ns`), at most [`HAND_OVER_LIMIT`], draining the topics meanwhile so that
/// nobody waits for this process: after the run's end, until the recorder has finished;
/// before it, until [`HAND_OVER_TICKS`] ticks sensed after the last press have their reward.
/// Returns early when the process is asked to stop.
fn hand_over(
    watch: &Watch,
    state: &Mutex<DashboardState>,
    ipc: &Ipc,
    last_sent_ns: Option<u64>,
) -> Result<(), RoleError> {
    let until = Instant::now() + HAND_OVER_LIMIT;
    let recorder = node_name(ipc.run(), Role::Record.name());
    // The first rewarded tick seen that was sensed after the last press.
    let mut first_after: Option<u64> = None;
    loop {
        let done = {
            let mut s = lock(state);
            watch.drain(&mut s)?;
            if s.numbers().ended {
                // Everything was published before the end, and the recorder takes it all
                // before it finishes.
                last_sent_ns.is_none()
                    || s.roles().any(|(r, st, _)| {
                        r == Role::Record && matches!(st, RoleStatus::FINISHED | RoleStatus::FAILED)
                    })
                    || !ipc::live_nodes(&recorder).iter().any(|(n, _)| *n == recorder)
            } else {
                match (last_sent_ns, s.last_reward()) {
                    (None, _) => true,
                    (Some(sent), Some(r)) => {
                        if first_after.is_none() && r.header.t_origin_ns > sent {
                            first_after = Some(r.header.seq);
                        }
                        first_after.is_some_and(|k| r.header.seq + 1 >= k + HAND_OVER_TICKS)
                    }
                    (Some(_), None) => false,
                }
            }
        };
        if done || termination_requested(ipc) || Instant::now() >= until {
            return Ok(());
        }
        // Woken by the next reward (about a tick), or by the time a frame takes.
        watch.rewards.wait_for_wakeup(FRAME);
    }
}

/// Does what Ctrl-C does in a terminal not in raw mode: SIGINT to the terminal's foreground
/// process group. Started by `acrl run` that is the whole run (which then stops as on any
/// Ctrl-C); attached from a second terminal, it is this process alone.
fn interrupt_foreground() {
    use rustix::process::{Signal, kill_process_group};
    if let Ok(group) = rustix::termios::tcgetpgrp(std::io::stdin()) {
        let _ = kill_process_group(group, Signal::INT);
    }
}

/// Reading a termination request consumes it; this puts it back (SIGTERM to this process,
/// which iceoryx2's handler turns into a request again), so that whatever waits after the
/// role returns (the linger before exit) ends at once instead of waiting for another signal.
fn ask_to_stop_again() {
    use rustix::process::{Signal, getpid, kill_process};
    let _ = kill_process(getpid(), Signal::TERM);
}
