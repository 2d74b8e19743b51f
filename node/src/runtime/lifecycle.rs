//! What every kind of role does around its own loop, the same for each: restore its state
//! (or start fresh), say it is ready, save its state after each unit of work and report how
//! far it is, and at the end make the last state durable and write its results. The loops
//! ([`super::tick`], [`super::clock`], [`super::free`], [`super::reader`]) differ only in
//! what they wait for and what a unit of work is.

use super::error::RoleError;
use super::session::Session;
use super::state::Persist;
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::RoleStatus;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A role process's state through its life: restored or fresh, saved, made durable.
pub struct Lifecycle<S> {
    persist: Persist,
    /// The role's state (with whatever the loop keeps beside it).
    pub st: S,
    /// Whether the state was restored: a restarted or swapped-in process.
    pub resumed: bool,
}

impl<S: Serialize + DeserializeOwned> Lifecycle<S> {
    /// Opens the role's state file and restores the newest state of this role, or starts
    /// from `fresh`.
    pub fn open(session: &Session, fresh: S) -> Result<Self, RoleError> {
        let (persist, restored) = Persist::open(session, &fresh)?;
        let resumed = restored.is_some();
        let st = restored.map_or(fresh, |(_, s)| s);
        Ok(Self { persist, st, resumed })
    }

    /// Tells the supervisor the role is ready, at `tick` (the next one it will do).
    pub fn ready(&self, session: &mut Session, tick: u64) {
        session.announce(RoleStatus::READY, tick);
    }

    /// Saves the state as the state after tick `tick`.
    pub fn save(&mut self, tick: u64) -> Result<(), RoleError> {
        self.persist.save(tick, &self.st)
    }

    /// Reports progress to the supervisor, at most every 100 ms.
    pub fn progress(&mut self, session: &mut Session) {
        session.progress(&mut self.persist);
    }

    /// Reports that the role is running now, whenever it last reported.
    pub fn running(&mut self, session: &mut Session) {
        session.report(&mut self.persist, RoleStatus::RUNNING);
    }

    /// The end: waits until the state saved last is on the disk, then writes the results:
    /// `ticks` done, the latency `histograms` and the role's own, which `results` makes of
    /// the last state.
    pub fn finish<T: Serialize>(
        &mut self,
        session: &Session,
        ticks: u64,
        histograms: &[LatencyHistogram],
        results: impl FnOnce(&S) -> T,
    ) -> Result<(), RoleError> {
        self.persist.sync()?;
        let results = results(&self.st);
        session.write_results(ticks, histograms, results)
    }
}
