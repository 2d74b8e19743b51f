//! How often the roles off the tick's path are woken. Features and reward close every tick,
//! so the arm's joint state wakes them on every tick. Emg and the simulated teacher run ticks
//! ahead of the loop and the recorder behind it: they read the joint states as they come but
//! are woken through [`Topic::Ticks`], which in lockstep the arm notifies only every few
//! ticks. Each wake-up the arm spares is a message and a scheduling decision on the tick's
//! CPU, and one wake-up fewer for the processes on the other one.

use super::ipc::{Ipc, Svc};
use acrl_feedback::Teacher;
use acrl_shared::services::Topic;
use acrl_shared::{Config, HumanSource, Mode};
use iceoryx2::port::notifier::Notifier;

/// How many ticks ahead of the arm the lockstep EMG runs: on a VM a wake-up on the other CPU
/// can take as long as a whole lockstep tick, and the EMG is woken only every
/// [`off_path_every`] ticks.
pub const EMG_LEAD: u64 = 8;

/// Every how many ticks the arm wakes the roles off the tick's path: in realtime on every
/// tick (a tick is long; the keyboard and a paced replay want each one); in lockstep every
/// half of the shortest lead those roles run ahead by, so that a tick finds its EMG and its
/// teacher's marks ready even when their wake-up is late by a few ticks.
pub fn off_path_every(cfg: &Config) -> u64 {
    if cfg.run.mode != Mode::Lockstep {
        return 1;
    }
    let mut lead = EMG_LEAD;
    if cfg.run.human == HumanSource::Teacher {
        lead = lead.min(Teacher::new(&cfg.feedback, cfg.run.rate_hz, 0).lead());
    }
    (lead / 2).max(1)
}

/// The arm's wake-up of the roles off the tick's path.
pub struct OffPathWake {
    notifier: Notifier<Svc>,
    every: u64,
}

impl OffPathWake {
    /// The notifier of [`Topic::Ticks`], woken every [`off_path_every`] ticks.
    pub fn open(ipc: &Ipc, cfg: &Config) -> Result<Self, String> {
        Ok(Self { notifier: ipc.event_notifier(Topic::Ticks)?, every: off_path_every(cfg) })
    }

    /// After the joint state of tick `k` is sent: wakes them if `k` is one of their ticks.
    pub fn tick(&self, k: u64) {
        if k.is_multiple_of(self.every) {
            self.now();
        }
    }

    /// Wakes them now (the warm-up round, the end of the run, a refresh, a restarted arm's
    /// first tick). A failed wake-up is not fatal: they drain on their next one.
    pub fn now(&self) {
        let _ = self.notifier.notify();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lockstep_wakes_within_half_the_shortest_lead_and_realtime_every_tick() {
        let mut cfg = Config::paper();
        cfg.run.mode = Mode::Lockstep;
        // The teacher's shortest reaction, 0.2 s at 33 Hz, is 7 ticks: woken every 3.
        assert_eq!(off_path_every(&cfg), 3);
        cfg.run.human = HumanSource::None;
        assert_eq!(off_path_every(&cfg), EMG_LEAD / 2);
        cfg.run.human = HumanSource::Teacher;
        cfg.feedback.teacher.delay_min_s = 0.0;
        assert_eq!(off_path_every(&cfg), 1, "a teacher that may press on the next tick");
        let mut realtime = Config::paper();
        realtime.run.mode = Mode::Realtime;
        assert_eq!(off_path_every(&realtime), 1);
    }
}
