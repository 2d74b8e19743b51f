//! The loop of the role that is the loop's clock, the arm: each tick it senses, publishes the
//! joint state, waits for that tick's action (until the deadline in realtime, for as long as
//! it takes in lockstep) and applies it or holds. The runtime does the protocol around it:
//! the warm-up round before tick 0, the epoch, the ticks missed while a realtime arm was down,
//! the resend of its last joint states after a restart, the wake-ups of the roles off the
//! tick's path, the end mark, the state saved after every tick, sense-to-act and the hop. In
//! lockstep it also waits for the recorder, as for any role: it runs no further ahead of the
//! recording's durable tick than `pace::record_window`.

use super::error::RoleError;
use super::lifecycle::Lifecycle;
use super::session::{Session, hop_histogram, record_hop};
use super::state::Sent;
use super::wait::{Wakeups, waitset};
use crate::ipc::LOOP_BUFFER;
use crate::pace::{self, OffPathWake};
use acrl_shared::Mode;
use acrl_shared::clock::{now_ns, sleep_until_ns};
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::{Action, Header, JointState, Recorded, Stamped};
use acrl_shared::services::Topic;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// How long the warm-up round may take.
const WARMUP_TIMEOUT: Duration = Duration::from_secs(10);

/// How the clock's run went, for its results.
#[derive(Debug, Clone, Copy)]
pub struct ClockRun {
    /// Seconds from its first tick to its end.
    pub elapsed_s: f64,
    /// Ticks it stepped in this process.
    pub stepped: u64,
    /// It was asked to stop before the run's last tick.
    pub interrupted: bool,
    /// The deadline of an action, ns.
    pub deadline_ns: u64,
}

/// The role that is the loop's clock.
pub trait ClockRole {
    /// All it must not lose.
    type State: Serialize + DeserializeOwned;
    /// What it reports at the end.
    type Results: Serialize;

    /// Its state at the start of a run.
    fn fresh(&self) -> Self::State;
    /// Opens what it needs (a servo) once its state is known; `resumed` for a restart.
    fn open(&mut self, st: &Self::State, resumed: bool) -> Result<(), RoleError>;
    /// Senses tick `k`; `None` if the joint is lost: the run ends before it.
    fn sense(&mut self, st: &mut Self::State, k: u64) -> Option<JointState>;
    /// Closes tick `k` with its action (`None`: none came in time), sensed at `t_sense`;
    /// returns the sense-to-act latency if the action was applied.
    fn act(&mut self, st: &mut Self::State, k: u64, action: Option<Action>, t_sense: u64) -> Option<u64>;
    /// `n` ticks went by while a realtime arm was down: the joint held.
    fn missed(&mut self, st: &mut Self::State, n: u64);
    /// Whether the run must end now (the joint is lost).
    fn lost(&self) -> bool;
    /// The closing joint state, after the last tick.
    fn last(&mut self, st: &Self::State) -> JointState;
    /// Its results, at the end.
    fn finish(&mut self, st: &Self::State, run: ClockRun) -> Self::Results;
}

/// What the clock's state file holds.
#[derive(Serialize, Deserialize)]
struct Saved<S> {
    /// The next tick to sense.
    next_tick: u64,
    /// When tick 0 sensed (realtime ticks are `epoch + k * period`).
    epoch_ns: u64,
    /// The last joint states sent ([`pace::arm_resend`]): a restarted arm sends them again,
    /// for the roles that read them behind the tick (the teacher, woken every few ticks, must
    /// see every tick; the joint states a dead arm had sent and it had not read yet died with
    /// the arm).
    sent: Sent<JointState>,
    role: S,
}

/// Runs the clock `role` until the run's last tick, a lost joint or a stop request; returns
/// the ticks done.
pub fn run<R: ClockRole>(session: &mut Session, mut role: R) -> Result<u64, RoleError> {
    let cfg = session.cfg.clone();
    let steps = cfg.run.steps;
    let realtime = cfg.run.mode == Mode::Realtime;
    let period_ns = (1e9 / cfg.run.rate_hz) as u64;
    let deadline_ns = (cfg.run.deadline_ms * 1e6) as u64;
    let joint_out = session.outbox::<JointState>(Topic::JointState)?;
    let off_path = OffPathWake::open(&session.ipc, &cfg)?;
    let actions = session.ipc.inbox::<Action>(Topic::Action, LOOP_BUFFER)?;
    let refresh = session.refresh_listener()?;
    let ws = waitset()?;
    let on_action = Wakeups::attach(&ws, &[actions.listener(), &refresh])?;
    // How far the recording is durable, and the wait for it (lockstep only).
    let recorded = session.ipc.inbox::<Recorded>(Topic::Recorded, 4)?;
    let ws_recorded = waitset()?;
    let on_recorded = Wakeups::attach(&ws_recorded, &[recorded.listener(), &refresh])?;
    let window = pace::record_window(&cfg);
    let mut durable = 0u64;

    let fresh =
        Saved { next_tick: 0, epoch_ns: 0, sent: Sent::new(pace::arm_resend(&cfg)), role: role.fresh() };
    let mut life = Lifecycle::open(session, fresh)?;
    let resumed = life.resumed;
    role.open(&life.st.role, resumed)?;
    let mut sense_to_act = LatencyHistogram::new("sense_to_act");
    let mut hop = hop_histogram(Topic::Action, session.role);
    life.ready(session, life.st.next_tick);

    // Waits for `seq`'s action until `due` (if given); `Err(true)` if asked to stop.
    let await_action = |seq: u64,
                        due: Option<u64>,
                        hop: &mut LatencyHistogram|
     -> Result<Result<Option<Action>, bool>, RoleError> {
        loop {
            while let Some(a) = actions.receive()? {
                if a.header.is_warmup() {
                    if seq == u64::MAX {
                        return Ok(Ok(Some(a)));
                    }
                    continue;
                }
                record_hop(hop, &a.header, now_ns());
                if a.header.seq == seq {
                    return Ok(Ok(Some(a)));
                }
            }
            let timeout = match due {
                Some(due) => match due.saturating_sub(now_ns()) {
                    0 => return Ok(Ok(None)),
                    left => Some(Duration::from_nanos(left)),
                },
                None => None,
            };
            let woken = on_action.wait(timeout)?;
            if woken.fired(1) {
                // A restarted role asks everybody to offer their recent samples again.
                joint_out.refresh();
                off_path.now();
            }
            if woken.stop {
                return Ok(Err(true));
            }
        }
    };

    if !resumed {
        // One round of the loop before tick 0 makes every process connect to every service,
        // so the first ticks do not pay for setting up shared memory.
        let now = now_ns();
        joint_out.send(JointState::marker(Header::new(0, now, now).with_flags(Header::WARMUP)))?;
        off_path.now();
        match await_action(u64::MAX, Some(now + WARMUP_TIMEOUT.as_nanos() as u64), &mut hop)? {
            Ok(Some(_)) => {}
            Ok(None) => {
                return Err(RoleError::WarmupTimeout(WARMUP_TIMEOUT));
            }
            Err(_) => return Err(RoleError::Interrupted("the warm-up round")),
        }
        life.st.epoch_ns = now_ns();
    } else {
        if realtime {
            // Time went on while the arm was down: the ticks it missed are gone (the joint held).
            let now_tick = (now_ns().saturating_sub(life.st.epoch_ns) / period_ns).min(steps);
            if now_tick > life.st.next_tick {
                role.missed(&mut life.st.role, now_tick - life.st.next_tick);
                life.st.next_tick = now_tick;
            }
        }
        life.st.sent.resend(&joint_out, |_| None)?;
        off_path.now();
    }

    // Waits until tick `k` is within the window of the recording's durable tick; `true` if
    // asked to stop meanwhile. Only a tick at the window's edge looks at the recorder's word.
    let mut await_recording = |k: u64| -> Result<bool, RoleError> {
        let mut woke = false;
        while k >= durable.saturating_add(window) {
            while let Some(r) = recorded.receive()? {
                durable = durable.max(r.header.seq);
            }
            if k < durable.saturating_add(window) {
                break;
            }
            if !woke {
                // The recorder may be asleep until its next wake-up: it has all it needs now.
                off_path.now();
                woke = true;
            }
            let woken = on_recorded.wait(None)?;
            if woken.fired(1) {
                joint_out.refresh();
                off_path.now();
            }
            if woken.stop {
                return Ok(true);
            }
        }
        Ok(false)
    };

    let started = now_ns();
    let first = life.st.next_tick;
    let mut interrupted = false;
    while life.st.next_tick < steps {
        let k = life.st.next_tick;
        if realtime {
            sleep_until_ns(life.st.epoch_ns + k * period_ns);
        } else if await_recording(k)? {
            interrupted = true;
            break;
        }
        let t_sense = now_ns();
        let Some(mut js) = role.sense(&mut life.st.role, k) else { break };
        js.header = Header::new(k, t_sense, now_ns());
        life.st.sent.send(&joint_out, js)?;
        off_path.tick(k);
        // A restarted learner sends this tick's action, or has sent it already: then it comes
        // as history once the supervisor asks everybody to refresh.
        let action = match await_action(k, realtime.then_some(t_sense + deadline_ns), &mut hop)? {
            Ok(a) => a,
            Err(_) => {
                interrupted = true;
                break;
            }
        };
        if let Some(latency) = role.act(&mut life.st.role, k, action, t_sense) {
            sense_to_act.record(latency);
        }
        life.st.next_tick = k + 1;
        life.save(k)?;
        if role.lost() {
            break;
        }
        life.progress(session);
    }
    let elapsed_s = (now_ns() - started) as f64 / 1e9;
    let mut last = role.last(&life.st.role);
    last.header = Header::new(life.st.next_tick, now_ns(), now_ns()).with_flags(Header::END);
    joint_out.send(last)?;
    off_path.now();

    let next_tick = life.st.next_tick;
    let run = ClockRun { elapsed_s, stepped: next_tick - first, interrupted, deadline_ns };
    life.finish(session, next_tick, &[sense_to_act, hop], |st| role.finish(&st.role, run))?;
    Ok(next_tick)
}
