//! The tick loop of a role that the loop's ticks drive: features, reward and learner, which
//! close every tick, and emg and the simulated teacher, which run ticks ahead of it. The role
//! declares its wiring and its step; this loop does the rest, the same for every role:
//!
//! 1. open the outbox, the inbox of the ticks that wake it, the inbox it only reads, the
//!    refresh event; restore the saved state (a restarted or swapped-in process) and send its
//!    last samples again, or prime a fresh one;
//! 2. on each wake: offer the history again on a refresh, drain the read-only inbox, take the
//!    ticks in order, answer the warm-up round, ignore a tick already stepped (a restarted
//!    producer sends some again), pass the end mark on;
//! 3. for each new tick: wait until the role says its inputs are complete (or their time is
//!    up), step it, wake the receivers once, save the state, report progress;
//! 4. at the end mark or a stop request: write the role's results and latency histograms.

use super::error::RoleError;
use super::lifecycle::Lifecycle;
use super::session::{Session, hop_histogram, record_hop};
use super::state::{Sent, TICK_PATH_RESEND};
use super::wait::{Wakeups, waitset};
use crate::ipc::{Inbox, LOOP_BUFFER, Outbox};
use acrl_shared::Mode;
use acrl_shared::clock::now_ns;
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::{Header, Sources, Stamped};
use acrl_shared::services::Topic;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::time::Duration;

/// How a role is connected to the loop.
#[derive(Debug, Clone, Copy)]
pub struct Wiring {
    /// The topic whose samples are the ticks the role steps (`joint_state`, `features`).
    pub ticks: Topic,
    /// The event that wakes it: the tick topic's own, or [`Topic::Ticks`] for a role that
    /// runs ahead of the loop and is woken only every few ticks (see `pace`).
    pub woken_by: Topic,
    /// The topic it only reads: drained on every wake, and waited for while a tick is not
    /// [`Ready::Now`].
    pub reads: Option<Topic>,
    /// Whether it follows the supervisor's announcements of the active sources.
    pub sources: bool,
    /// Whether it is on the tick's path: it answers the warm-up round with an empty sample.
    pub echo_warmup: bool,
    /// Whether it passes the end mark on to its receivers.
    pub forward_end: bool,
    /// In realtime only the newest tick can still meet its deadline: a backlog (a restarted
    /// process finds one in the history) is dropped but for the newest tick.
    pub newest_only: bool,
    /// How many of its last samples it keeps, to send again after a restart.
    pub resend: usize,
}

impl Wiring {
    /// A role on the tick's path: woken by each sample of `ticks`, reading `reads`, answering
    /// the warm-up round.
    pub fn on_the_path(ticks: Topic, reads: Topic) -> Self {
        Self {
            ticks,
            woken_by: ticks,
            reads: Some(reads),
            sources: false,
            echo_warmup: true,
            forward_end: false,
            newest_only: false,
            resend: TICK_PATH_RESEND,
        }
    }

    /// A role that runs ahead of the loop: it reads the joint states, woken every few ticks
    /// by [`Topic::Ticks`], and keeps its last `resend` samples.
    pub fn ahead(resend: usize) -> Self {
        Self {
            ticks: Topic::JointState,
            woken_by: Topic::Ticks,
            reads: None,
            sources: false,
            echo_warmup: false,
            forward_end: false,
            newest_only: false,
            resend,
        }
    }
}

/// One tick to step.
#[derive(Debug, Clone, Copy)]
pub struct Tick<W> {
    /// The tick's number.
    pub k: u64,
    /// The sample that brought it.
    pub sample: W,
    /// When that sample was received.
    pub arrived_ns: u64,
    /// Ticks before it were never stepped (realtime, after an outage).
    pub after_gap: bool,
}

impl<W: Stamped> Tick<W> {
    /// The header of this tick's output: the tick's number and origin, published now.
    pub fn header(&self) -> Header {
        Header::new(self.k, self.sample.header().t_origin_ns, now_ns())
    }
}

/// Whether a tick's inputs are complete.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ready {
    /// Step it now.
    Now,
    /// Wait for the read-only topic; at the time given (CLOCK_MONOTONIC, ns), step anyway.
    Wait(Option<u64>),
}

/// Where a role's step sends its samples: kept for a resend, and the receivers woken once
/// when the step is done.
pub struct Emit<'a, T: Stamped> {
    out: &'a Outbox<T>,
    /// The samples kept for a resend (none for a role on its own clock).
    sent: Option<&'a mut Sent<T>>,
    any: bool,
}

impl<'a, T: Stamped> Emit<'a, T> {
    pub(super) fn new(out: &'a Outbox<T>, sent: Option<&'a mut Sent<T>>) -> Self {
        Self { out, sent, any: false }
    }

    /// Sends `sample`.
    pub fn send(&mut self, sample: T) -> Result<(), RoleError> {
        self.any = true;
        match &mut self.sent {
            Some(sent) => sent.send_quietly(self.out, sample),
            None => self.out.send_quietly(sample),
        }
        .map_err(RoleError::Ipc)
    }

    /// Wakes the receivers if anything was sent.
    pub(super) fn done(self) {
        if self.any {
            self.out.wake();
        }
    }
}

/// A role that the ticks drive: its wiring, its state and its step.
pub trait TickRole {
    /// The samples of the tick topic.
    type Ticks: Stamped;
    /// The samples of the read-only topic (any [`Stamped`] type if it reads none).
    type Reads: Stamped;
    /// What it sends.
    type Out: Stamped + Serialize + DeserializeOwned;
    /// All it must not lose: saved after every tick, restored by its next process.
    type State: Serialize + DeserializeOwned;
    /// What it reports at the end.
    type Results: Serialize;

    /// Its outbox's topic.
    const OUT: Topic;

    /// How it is connected.
    fn wiring(&self) -> Wiring;
    /// Its state at the start of a run.
    fn fresh(&self) -> Self::State;
    /// Opens what it needs once its state is known (a device), before it says it is ready:
    /// an error here stops the run at start-up with this message.
    fn open(&mut self, _st: &Self::State) -> Result<(), RoleError> {
        Ok(())
    }
    /// Sends what a fresh state sends before the first tick (the first ticks' EMG, the
    /// teacher's first marks).
    fn prime(&mut self, _st: &mut Self::State, _out: &mut Emit<'_, Self::Out>) -> Result<(), RoleError> {
        Ok(())
    }
    /// Takes a sample of the read-only topic; `next_tick` is the next tick to step.
    fn take(&mut self, _st: &mut Self::State, _next_tick: u64, _sample: &Self::Reads) {}
    /// Takes the supervisor's announcement of the active sources.
    fn on_sources(&mut self, _sources: &Sources) {}
    /// Whether tick `tick` can be stepped.
    fn ready(&self, _st: &Self::State, _tick: &Tick<Self::Ticks>) -> Ready {
        Ready::Now
    }
    /// Steps one tick: its inputs in, its samples out.
    fn step(
        &mut self,
        st: &mut Self::State,
        tick: &Tick<Self::Ticks>,
        out: &mut Emit<'_, Self::Out>,
    ) -> Result<(), RoleError>;
    /// For a resend after a restart: the group a sample belongs to. Samples of a group belong
    /// together, and the oldest group may have lost its first samples to the window: it is
    /// not sent again. `None`: every kept sample is sent again.
    fn resend_group(_sample: &Self::Out) -> Option<u64> {
        None
    }
    /// Its results, at the end.
    fn finish(&mut self, st: &Self::State) -> Self::Results;
}

/// What the state file holds: the role's state and the runtime's own.
#[derive(Serialize, Deserialize)]
pub struct Saved<S, T> {
    /// The next tick to step.
    pub next_tick: u64,
    /// The last samples sent.
    pub sent: Sent<T>,
    /// The role's own state.
    pub role: S,
}

/// The inboxes of a role.
struct Inputs<R: TickRole> {
    ticks: Inbox<R::Ticks>,
    reads: Option<Inbox<R::Reads>>,
    sources: Option<Inbox<Sources>>,
}

/// The inbound hop latencies of a role: of its ticks and of what it reads.
struct Hops {
    ticks: LatencyHistogram,
    reads: Option<LatencyHistogram>,
}

impl<R: TickRole> Inputs<R> {
    /// Takes in the sources and the read-only topic.
    fn drain_reads(
        &self,
        role: &mut R,
        st: &mut Saved<R::State, R::Out>,
        hops: &mut Hops,
    ) -> Result<(), RoleError> {
        if let Some(sources) = &self.sources {
            while let Some(s) = sources.receive()? {
                role.on_sources(&s);
            }
        }
        let (Some(reads), Some(hop)) = (&self.reads, &mut hops.reads) else { return Ok(()) };
        while let Some(s) = reads.receive()? {
            if s.header().is_warmup() {
                continue;
            }
            record_hop(hop, s.header(), now_ns());
            role.take(&mut st.role, st.next_tick, &s);
        }
        Ok(())
    }
}

/// Runs `role` in this process until the run's end mark or a stop request; returns the next
/// tick it would have stepped.
pub fn run<R: TickRole>(session: &mut Session, mut role: R) -> Result<u64, RoleError> {
    let w = role.wiring();
    let realtime = session.cfg.run.mode == Mode::Realtime;
    let out = session.outbox::<R::Out>(R::OUT)?;
    let me = session.role;
    let inputs = Inputs::<R> {
        ticks: session.ipc.inbox_woken_by(w.ticks, w.woken_by, LOOP_BUFFER)?,
        reads: w.reads.map(|t| session.ipc.inbox(t, LOOP_BUFFER)).transpose()?,
        sources: if w.sources { Some(session.ipc.inbox(Topic::Sources, 4)?) } else { None },
    };
    let mut hops = Hops { ticks: hop_histogram(w.ticks, me), reads: w.reads.map(|t| hop_histogram(t, me)) };
    let refresh = session.refresh_listener()?;
    // Woken by the ticks; the read-only topic is waited for only while a tick is not ready.
    let ws = waitset()?;
    let on_tick = Wakeups::attach(&ws, &[inputs.ticks.listener(), &refresh])?;
    let ws_reads = waitset()?;
    let mut reads_listeners: Vec<_> = inputs.reads.iter().map(|r| r.listener()).collect();
    reads_listeners.push(&refresh);
    let refresh_bit = reads_listeners.len() - 1;
    let on_reads = Wakeups::attach(&ws_reads, &reads_listeners)?;

    let fresh = Saved { next_tick: 0, sent: Sent::new(w.resend), role: role.fresh() };
    let mut life = Lifecycle::open(session, fresh)?;
    role.open(&life.st.role)?;
    life.ready(session, life.st.next_tick);
    if life.resumed {
        life.st.sent.resend(&out, R::resend_group)?;
    } else {
        let st = &mut life.st;
        let mut emit = Emit::new(&out, Some(&mut st.sent));
        role.prime(&mut st.role, &mut emit)?;
        emit.done();
        life.save(0)?;
    }

    let mut pending: VecDeque<(R::Ticks, u64)> = VecDeque::with_capacity(LOOP_BUFFER);
    let mut delivered = false;
    let mut stop = false;
    while !stop {
        let woken = on_tick.wait(None)?;
        stop = woken.stop;
        if woken.fired(1) {
            out.refresh();
        }
        inputs.drain_reads(&mut role, &mut life.st, &mut hops)?;
        while let Some(s) = inputs.ticks.receive()? {
            let h = *s.header();
            if h.is_warmup() {
                if w.echo_warmup {
                    out.send(R::Out::marker(h))?;
                }
                continue;
            }
            let now = now_ns();
            record_hop(&mut hops.ticks, &h, now);
            if h.is_end() || h.seq >= life.st.next_tick {
                pending.push_back((s, now));
            }
        }
        if realtime && w.newest_only {
            keep_newest(&mut pending);
        }
        while let Some((s, arrived_ns)) = pending.pop_front() {
            let h = *s.header();
            if h.is_end() {
                if w.forward_end {
                    out.send(R::Out::marker(
                        Header::new(h.seq, h.t_origin_ns, now_ns()).with_flags(Header::END),
                    ))?;
                }
                return finish(session, &mut life, &mut role, hops);
            }
            if h.seq < life.st.next_tick {
                continue;
            }
            let tick = Tick { k: h.seq, sample: s, arrived_ns, after_gap: h.seq > life.st.next_tick };
            // The role's inputs for this tick, for as long as it says.
            while let Ready::Wait(until) = role.ready(&life.st.role, &tick) {
                let timeout = match until {
                    Some(t) => match t.saturating_sub(now_ns()) {
                        0 => break,
                        left => Some(Duration::from_nanos(left)),
                    },
                    None => None,
                };
                let woken = on_reads.wait(timeout)?;
                stop = woken.stop;
                if woken.fired(refresh_bit) {
                    out.refresh();
                }
                inputs.drain_reads(&mut role, &mut life.st, &mut hops)?;
                if stop {
                    break;
                }
            }
            if stop {
                break;
            }
            let st = &mut life.st;
            let mut emit = Emit::new(&out, Some(&mut st.sent));
            role.step(&mut st.role, &tick, &mut emit)?;
            emit.done();
            st.next_tick = tick.k + 1;
            life.save(tick.k)?;
            if delivered {
                life.progress(session);
            } else {
                // A swapped-in process says at once that it delivers, so the old one can go.
                life.running(session);
                delivered = true;
            }
        }
    }
    finish(session, &mut life, &mut role, hops)
}

/// Drops every pending tick but the newest (and an end mark after it).
fn keep_newest<T: Stamped>(pending: &mut VecDeque<(T, u64)>) {
    if pending.len() < 2 {
        return;
    }
    let end = pending.iter().any(|(s, _)| s.header().is_end());
    let newest = pending.iter().rposition(|(s, _)| !s.header().is_end()).map(|i| pending[i]);
    pending.clear();
    pending.extend(newest);
    if end {
        pending.push_back((T::marker(Header::default().with_flags(Header::END)), 0));
    }
}

fn finish<R: TickRole>(
    session: &Session,
    life: &mut Lifecycle<Saved<R::State, R::Out>>,
    role: &mut R,
    hops: Hops,
) -> Result<u64, RoleError> {
    let mut all = vec![hops.ticks];
    all.extend(hops.reads);
    let next_tick = life.st.next_tick;
    life.finish(session, next_tick, &all, |st| role.finish(&st.role))?;
    Ok(next_tick)
}
