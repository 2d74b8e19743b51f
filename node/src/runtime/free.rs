//! The loop of a role on its own clock: the EMG sampling at 200 Hz in realtime, from the
//! simulated person or a device. It reads the ticks only to learn the run's epoch from the
//! first one and to stop at the end mark; between its samples the runtime offers its history
//! on a refresh, saves its state and reports progress.

use super::error::RoleError;
use super::lifecycle::Lifecycle;
use super::session::Session;
use super::tick::Emit;
use super::wait::{Wakeups, termination_requested, waitset};
use crate::ipc::LOOP_BUFFER;
use acrl_shared::messages::{JointState, Stamped};
use acrl_shared::services::Topic;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::time::Duration;

/// A role that produces samples at its own pace.
pub trait FreeRole {
    /// What it sends.
    type Out: Stamped;
    /// All it must not lose.
    type State: Serialize + DeserializeOwned;
    /// What it reports at the end.
    type Results: Serialize;

    /// Its outbox's topic.
    const OUT: Topic;

    /// Its state at the start of a run.
    fn fresh(&self) -> Self::State;
    /// Opens what it needs once its state is known (a device), before it says it is ready:
    /// an error here stops the run at start-up with this message.
    fn open(&mut self, _st: &Self::State) -> Result<(), RoleError> {
        Ok(())
    }
    /// Before the run's first tick, how often [`FreeRole::idle`] is called (`None`: never).
    fn idle_every(&self) -> Option<Duration> {
        None
    }
    /// Called while the run has not ticked yet (an armband's samples are thrown away).
    fn idle(&mut self) {}
    /// The run's tick 0 sensed at `epoch_ns`: catch up with the time gone by.
    fn start(&mut self, st: &mut Self::State, epoch_ns: u64);
    /// Sends its next samples, keeping its own pace (it sleeps until their time); returns the
    /// tick they belong to, or `None` when it has nothing more to send for now.
    fn next(&mut self, st: &mut Self::State, out: &mut Emit<'_, Self::Out>)
    -> Result<Option<u64>, RoleError>;
    /// Its results, at the end.
    fn finish(&mut self, st: &Self::State) -> Self::Results;
}

/// Runs `role` in this process until the run's end mark or a stop request; returns the number
/// of the last tick it sent samples for, plus one.
pub fn run<R: FreeRole>(session: &mut Session, mut role: R) -> Result<u64, RoleError> {
    let out = session.outbox::<R::Out>(R::OUT)?;
    let joints = session.ipc.inbox_woken_by::<JointState>(Topic::JointState, Topic::Ticks, LOOP_BUFFER)?;
    let refresh = session.refresh_listener()?;
    let ws = waitset()?;
    let wakeups = Wakeups::attach(&ws, &[joints.listener(), &refresh])?;
    let mut life = Lifecycle::open(session, role.fresh())?;
    role.open(&life.st)?;
    life.ready(session, 0);
    let period_ns = 1e9 / session.cfg.run.rate_hz;
    let mut ticks = 0;

    // The run's epoch, from its first tick.
    let epoch = loop {
        if let Some(js) = joints.receive()?
            && !js.header.is_warmup()
        {
            if js.header.is_end() {
                return finish(session, &mut life, &mut role, ticks);
            }
            break js.header.t_origin_ns.saturating_sub((js.header.seq as f64 * period_ns) as u64);
        }
        if wakeups.wait(role.idle_every())?.stop {
            return finish(session, &mut life, &mut role, ticks);
        }
        role.idle();
    };
    role.start(&mut life.st, epoch);
    'run: loop {
        let mut emit = Emit::new(&out, None);
        let sent = role.next(&mut life.st, &mut emit)?;
        emit.done();
        match sent {
            Some(tick) => {
                life.save(tick)?;
                life.progress(session);
                ticks = ticks.max(tick + 1);
            }
            None => {
                // Nothing to send for now: wait for the end of the run, looking again at the
                // role's pace (a source on a quiet link sends again when the link is back).
                let woken = wakeups.wait(role.idle_every())?;
                if woken.fired(1) {
                    out.refresh();
                }
                if woken.stop {
                    break;
                }
            }
        }
        while let Some(js) = joints.receive()? {
            if js.header.is_end() {
                break 'run;
            }
        }
        joints.drain_events();
        if refresh.try_wait(|_| {}).is_ok_and(|n| n > 0) {
            out.refresh();
        }
        if termination_requested(&session.ipc) {
            break;
        }
    }
    finish(session, &mut life, &mut role, ticks)
}

fn finish<R: FreeRole>(
    session: &Session,
    life: &mut Lifecycle<R::State>,
    role: &mut R,
    ticks: u64,
) -> Result<u64, RoleError> {
    life.finish(session, ticks, &[], |st| role.finish(st))?;
    Ok(ticks)
}
