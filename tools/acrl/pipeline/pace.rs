//! How often the roles off the tick's path are woken. Features and reward close every tick,
//! so the arm's joint state wakes them on every tick. Emg and the simulated teacher run ticks
//! ahead of the loop and the recorder behind it: they read the joint states as they come but
//! are woken through events of their own ([`Topic::Ticks`], [`Topic::RecordTicks`]), which in
//! lockstep the arm notifies only every few ticks. Each wake-up the arm spares is a message
//! and a scheduling decision on the tick's CPU, and one wake-up fewer for the processes on
//! the other one.

use super::ipc::{Ipc, Svc};
use acrl_shared::services::Topic;
use acrl_shared::{Config, HumanSource, Mode};
use iceoryx2::port::notifier::Notifier;

/// How many ticks ahead of the arm the lockstep EMG runs: on a VM a wake-up on the other CPU
/// can take as long as a whole lockstep tick, and the EMG is woken only every
/// [`ahead_every`] ticks.
pub const EMG_LEAD: u64 = 8;

/// Every how many lockstep ticks the recorder is woken. It waits for nothing and nothing
/// waits for it; the samples of these ticks (some 10 a tick) wait in its buffers, which hold
/// [`super::ipc::RECORDER_BUFFER`] per topic.
pub const RECORD_EVERY: u64 = 64;

/// Every how many ticks the arm wakes emg and feedback: in realtime on every tick (a tick is
/// long; the keyboard and a paced replay want each one); in lockstep every half of the
/// shortest lead they run ahead by, so that a tick finds its EMG and its teacher's marks ready
/// even when their wake-up is late by a few ticks.
pub fn ahead_every(cfg: &Config) -> u64 {
    if cfg.run.mode != Mode::Lockstep {
        return 1;
    }
    let mut lead = EMG_LEAD;
    if cfg.run.human == HumanSource::Teacher {
        lead = lead.min(teacher_lead(cfg));
    }
    (lead / 2).max(1)
}

/// The simulated teacher's lead: how many ticks past the last one it saw it has closed.
fn teacher_lead(cfg: &Config) -> u64 {
    acrl_shared::world::teacher(cfg, 0).lead()
}

/// How many of its last joint states a restarted arm sends again, for the teacher, which reads
/// them behind the tick: it is never more than its lead and one tick behind the arm (the
/// reward of the next tick would wait for its marks, and the arm for that reward); one more
/// for the arm restored from its older state slot.
pub fn arm_resend(cfg: &Config) -> usize {
    teacher_lead(cfg) as usize + 2
}

/// Every how many ticks the arm wakes the recorder: [`RECORD_EVERY`] in lockstep, every tick
/// in realtime.
pub fn record_every(cfg: &Config) -> u64 {
    if cfg.run.mode == Mode::Lockstep { RECORD_EVERY } else { 1 }
}

/// The arm's wake-ups of the roles off the tick's path.
pub struct OffPathWake {
    ahead: Notifier<Svc>,
    record: Notifier<Svc>,
    ahead_every: u64,
    record_every: u64,
}

impl OffPathWake {
    /// The notifiers of [`Topic::Ticks`] and [`Topic::RecordTicks`].
    pub fn open(ipc: &Ipc, cfg: &Config) -> Result<Self, String> {
        Ok(Self {
            ahead: ipc.event_notifier(Topic::Ticks)?,
            record: ipc.event_notifier(Topic::RecordTicks)?,
            ahead_every: ahead_every(cfg),
            record_every: record_every(cfg),
        })
    }

    /// After the joint state of tick `k` is sent: wakes those whose tick `k` is.
    pub fn tick(&self, k: u64) {
        // A failed wake-up is not fatal: they drain on their next one.
        if k.is_multiple_of(self.ahead_every) {
            let _ = self.ahead.notify();
        }
        if k.is_multiple_of(self.record_every) {
            let _ = self.record.notify();
        }
    }

    /// Wakes them all now (the warm-up round, the end of the run, a refresh, a restarted
    /// arm's first tick).
    pub fn now(&self) {
        let _ = self.ahead.notify();
        let _ = self.record.notify();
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
        assert_eq!(ahead_every(&cfg), 3);
        assert_eq!(record_every(&cfg), RECORD_EVERY);
        cfg.run.human = HumanSource::None;
        assert_eq!(ahead_every(&cfg), EMG_LEAD / 2);
        cfg.run.human = HumanSource::Teacher;
        cfg.feedback.teacher.delay_min_s = 0.0;
        assert_eq!(ahead_every(&cfg), 1, "a teacher that may press on the next tick");
        // A slower teacher runs further ahead, and a restarted arm sends it more again.
        assert_eq!(arm_resend(&Config::paper()), 9, "7 ticks of lead, and two more");
        let mut slow = Config::paper();
        slow.feedback.teacher.delay_min_s = 1.0;
        slow.feedback.teacher.delay_max_s = 2.0;
        assert_eq!(arm_resend(&slow), 35, "1 s at 33 Hz");
        let mut realtime = Config::paper();
        realtime.run.mode = Mode::Realtime;
        assert_eq!((ahead_every(&realtime), record_every(&realtime)), (1, 1));
    }
}
