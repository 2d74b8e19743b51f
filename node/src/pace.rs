//! How often the roles off the tick's path are woken. Features and reward close every tick,
//! so the arm's joint state wakes them on every tick. Emg and the simulated teacher run ticks
//! ahead of the loop and the recorder behind it: they read the joint states as they come but
//! are woken through events of their own ([`Topic::Ticks`], [`Topic::RecordTicks`]), which in
//! lockstep the arm notifies only every few ticks. Each wake-up the arm spares is a message
//! and a scheduling decision on the tick's CPU, and one wake-up fewer for the processes on
//! the other one.

use super::ipc::{Ipc, Svc};
use crate::ipc::IpcError;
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

/// The most messages a lockstep tick brings on one topic, for a teacher's feedback: a mark and
/// a press (a press is decided at most once a tick), and one more for a wrong key.
const FEEDBACK_PER_TICK: u64 = 3;

/// How many ticks the lockstep arm may run ahead of the recorder's durable tick (the first
/// tick whose samples are not all in a closed chunk yet). Whatever a recorder killed now had
/// not made durable is then still in its publishers' history ([`super::ipc::HISTORY`] samples
/// a topic), and its next generation receives it again: half of the history holds the ticks
/// of the window and those the EMG and the teacher run ahead by, on the topic with the most
/// messages a tick. The recorder closes a chunk every half window, so a live recorder never
/// holds the loop up.
pub fn record_window(cfg: &Config) -> u64 {
    let emg_per_tick = (cfg.emg.sample_rate_hz / cfg.run.rate_hz).ceil() as u64 + 1;
    let per_tick = emg_per_tick.max(FEEDBACK_PER_TICK);
    let ahead = EMG_LEAD.max(teacher_lead(cfg)) + ahead_every(cfg);
    (super::ipc::HISTORY as u64 / 2 / per_tick).saturating_sub(ahead).max(RECORD_EVERY + 1)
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
    pub fn open(ipc: &Ipc, cfg: &Config) -> Result<Self, IpcError> {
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

    #[test]
    fn what_the_lockstep_arm_runs_ahead_of_the_recording_fits_the_history() {
        let cfg = Config::paper();
        let window = record_window(&cfg);
        // Seven EMG samples a tick, 7 + 3 ticks of lead: 2048 / 8 - 11.
        assert_eq!(window, 245);
        // The EMG of the window and of its lead, at the most a tick brings, is in the history.
        let lead = EMG_LEAD + ahead_every(&cfg);
        assert!((window + lead) * 8 <= crate::ipc::HISTORY as u64);
        assert!(window > 2 * RECORD_EVERY, "the recorder is woken twice within a window");
    }
}
