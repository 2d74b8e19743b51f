//! The loop of a role that reads the run from behind, at its own pace: the recorder. It is
//! woken by an event of its own (the arm's, every few ticks) and by its own timer; on each
//! wake it takes what is pending and tells the loop whether to save its state, report
//! progress, close or stop. The runtime does the rest: the state restored and saved, the
//! outboxes offered again on a refresh, the wait for the last samples once the run is over,
//! the state made durable and the results written.

use super::error::RoleError;
use super::lifecycle::Lifecycle;
use super::session::Session;
use super::wait::{Wakeups, waitset};
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::services::Topic;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::time::Duration;

/// What the loop does after a wake.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Turn {
    /// Save the state as the state after this tick.
    pub save: Option<u64>,
    /// Report progress (something was taken).
    pub progressed: bool,
    /// What comes next.
    pub next: Next,
}

/// What comes after a wake.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Next {
    /// Wait for the next wake.
    #[default]
    Wait,
    /// The run is over: take what is left ([`ReaderRole::closing`]), then finish.
    Close,
    /// Finish at once, before progress is reported (the role cannot go on: a full disk).
    Stop,
}

/// How a reader ends.
pub struct Ending<T> {
    /// What it counts as done (the recorder: the messages written).
    pub count: u64,
    /// Save the state as the state after this tick before it is made durable.
    pub save: u64,
    /// Its results.
    pub results: T,
    /// The latency of the hops it measured, written beside every other role's.
    pub hops: Vec<LatencyHistogram>,
    /// The error it stops with once its results are written (the results may not fit).
    pub then: Option<RoleError>,
}

/// A role that reads the run at its own pace.
pub trait ReaderRole {
    /// All it must not lose.
    type State: Serialize + DeserializeOwned + Default;
    /// What it reports at the end.
    type Results: Serialize;

    /// The event that wakes it.
    const WOKEN_BY: Topic;
    /// It is woken at least this often.
    const EVERY: Duration;

    /// One wake: takes what is pending; `stop` if the process was asked to stop.
    fn woken(&mut self, st: &mut Self::State, stop: bool) -> Result<Turn, RoleError>;
    /// The run is over: takes what is left, waiting for its next wake-up with `wait` (for at
    /// most the time given) while it must.
    fn closing(&mut self, st: &mut Self::State, wait: &mut dyn FnMut(Duration)) -> Result<(), RoleError>;
    /// Ends the role's work; the last state is saved as it says.
    fn finish(self, st: &mut Self::State) -> Result<Ending<Self::Results>, RoleError>;
}

/// Opens the role that `open` makes of the restored or fresh state and runs it until it
/// closes or stops; returns what it counts as done.
pub fn run<R: ReaderRole>(
    session: &mut Session,
    open: impl FnOnce(&Session, &R::State) -> Result<R, RoleError>,
) -> Result<u64, RoleError> {
    let mut life = Lifecycle::open(session, R::State::default())?;
    let mut role = open(session, &life.st)?;
    let refresh = session.refresh_listener()?;
    let woken_by = session.ipc.event_listener(R::WOKEN_BY)?;
    let ws = waitset()?;
    let wakeups = Wakeups::attach(&ws, &[&woken_by, &refresh])?;
    life.ready(session, 0);
    loop {
        let woken = wakeups.wait(Some(R::EVERY))?;
        if woken.fired(1) {
            // A restarted role reads what this one told the loop from the history.
            session.refresh_outboxes();
        }
        let turn = role.woken(&mut life.st, woken.stop)?;
        if let Some(tick) = turn.save {
            life.save(tick)?;
        }
        if turn.next == Next::Stop {
            break;
        }
        if turn.progressed {
            life.progress(session);
        }
        if turn.next == Next::Close {
            // The stop request is sticky (the WaitSet returns at once from now on): the
            // last samples are waited for on the role's own wake-up alone.
            role.closing(&mut life.st, &mut |d| {
                let _ = woken_by.timed_wait(|_| {}, d);
            })?;
            break;
        }
    }
    let ending = role.finish(&mut life.st)?;
    life.save(ending.save)?;
    let written = life.finish(session, ending.count, &ending.hops, |_| ending.results);
    match ending.then {
        // The role's own error comes first, whether or not the results could be written.
        Some(e) => Err(e),
        None => written.map(|()| ending.count),
    }
}
