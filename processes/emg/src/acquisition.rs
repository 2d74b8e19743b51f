//! EMG acquisition from the simulated person: their intent for each joint, the raw 8-channel
//! EMG it gives and the conditioning of each joint's channel group into its `s_emg`, sample by
//! sample. The in-process trial and the emg role both take their EMG through it, so the two
//! can differ only in transport.

use crate::{ChannelGroup, Conditioner, EmgParams, EmgSimulator, Intent, RawEmg, samples_through_tick};
use acrl_arm::JointVec;
use serde::{Deserialize, Serialize};

/// The simulated person's EMG, taken and conditioned in order.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EmgAcquisition {
    /// One intent per joint.
    intents: Vec<Intent>,
    sim: EmgSimulator,
    /// One conditioner per joint, over its channel group.
    conditioners: Vec<Conditioner>,
    /// The samples per second and the ticks per second.
    emg_rate: f64,
    tick_rate: f64,
    /// Samples taken so far.
    taken: u64,
}

impl EmgAcquisition {
    /// The EMG of a person with one `intent` per joint, each joint's signal from its channel
    /// group in `groups`, at `emg`'s rate, the control loop ticking at `tick_rate` Hz; `seed`
    /// seeds the simulator's noise.
    pub fn new(
        emg: &EmgParams,
        groups: &[ChannelGroup],
        intents: Vec<Intent>,
        tick_rate: f64,
        seed: u64,
    ) -> Self {
        assert_eq!(groups.len(), intents.len(), "one channel group per joint's intent");
        Self {
            intents,
            sim: EmgSimulator::with_groups(emg, groups, seed),
            conditioners: groups.iter().map(|g| Conditioner::of_group(g, emg.tau)).collect(),
            emg_rate: emg.sample_rate_hz,
            tick_rate,
            taken: 0,
        }
    }

    /// The joints' reaches when sample `n` is taken.
    #[inline]
    fn reaches(&mut self, n: u64) -> JointVec {
        let mut r = JointVec::zeros();
        for (r, intent) in r.iter_mut().zip(self.intents.iter_mut()) {
            *r = intent.reach(n);
        }
        r
    }

    /// Feeds `raw` to every joint's conditioner; returns the joints' `s_emg`.
    #[inline]
    fn push(&mut self, raw: &RawEmg) -> JointVec {
        let mut s = JointVec::zeros();
        for (s, c) in s.iter_mut().zip(self.conditioners.iter_mut()) {
            *s = c.push(raw);
        }
        s
    }

    /// Takes the samples through tick `k`'s sensing time and returns each joint's `s_emg` then.
    #[inline(always)] // into the tick: it is the in-process trial's hottest call
    pub fn through_tick(&mut self, k: u64) -> JointVec {
        let until = samples_through_tick(k, self.emg_rate, self.tick_rate);
        for n in self.taken..until {
            let reaches = self.reaches(n);
            let raw = self.sim.next_joints(&reaches);
            for c in &mut self.conditioners {
                c.push(&raw);
            }
        }
        self.taken = self.taken.max(until);
        self.s_emg()
    }

    /// Each joint's current `s_emg`.
    pub fn s_emg(&self) -> JointVec {
        let mut s = JointVec::zeros();
        for (s, c) in s.iter_mut().zip(&self.conditioners) {
            *s = c.s_emg();
        }
        s
    }

    /// Takes the next sample: its raw channels and each joint's `s_emg` after it.
    pub fn next_sample(&mut self) -> (RawEmg, JointVec) {
        let reaches = self.reaches(self.taken);
        let raw = self.sim.next_joints(&reaches);
        let s_emg = self.push(&raw);
        self.taken += 1;
        (raw, s_emg)
    }

    /// Conditions `raw`, the next sample of a device or a recording, in place of a simulated one.
    pub fn condition(&mut self, raw: &RawEmg) -> JointVec {
        let s_emg = self.push(raw);
        self.taken += 1;
        s_emg
    }

    /// How many joints' signals it conditions.
    pub fn joints(&self) -> usize {
        self.conditioners.len()
    }

    /// Samples taken (or conditioned) so far.
    pub fn taken(&self) -> u64 {
        self.taken
    }

    /// Counts `n` samples as gone by without taking them (a device's samples skipped, the
    /// time a realtime process was down).
    pub fn skip(&mut self, n: u64) {
        self.taken += n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conditioner::tests::params;
    use acrl_arm::TrajectoryParams;

    fn target(phase_s: f64) -> TrajectoryParams {
        TrajectoryParams { low: 0.5, high: 1.1, period_s: 12.0, transition_s: 1.0, phase_s }
    }

    #[test]
    fn each_joint_signal_follows_its_own_target() {
        let p = params();
        let groups = [
            ChannelGroup { flexors: vec![0, 1], extensors: vec![4, 5] },
            ChannelGroup { flexors: vec![2, 3], extensors: vec![6, 7] },
        ];
        // The second joint reaches half a period later.
        let intents = vec![Intent::new(&target(0.0), 200.0, 0.1), Intent::new(&target(6.0), 200.0, 0.1)];
        let mut acq = EmgAcquisition::new(&p, &groups, intents, 33.0, 3);
        let mut at = |t: f64| acq.through_tick((t * 33.0) as u64);
        let (early, late) = (at(4.0), at(10.0));
        // At 4 s the first joint holds its reach, the second its retract; at 10 s the other way.
        assert!(early[0] > 2.0 * early[1], "{early}");
        assert!(late[1] > 2.0 * late[0], "{late}");
        assert!(early.iter().skip(2).all(|&v| v == 0.0));
    }

    #[test]
    fn sample_by_sample_and_tick_by_tick_agree() {
        let p = params();
        let groups = [p.group(), ChannelGroup { flexors: vec![2], extensors: vec![7] }];
        let intents = || vec![Intent::new(&target(0.0), 200.0, 0.1), Intent::new(&target(3.0), 200.0, 0.1)];
        let mut by_tick = EmgAcquisition::new(&p, &groups, intents(), 33.0, 8);
        let mut by_sample = EmgAcquisition::new(&p, &groups, intents(), 33.0, 8);
        for k in 0..2000 {
            let s = by_tick.through_tick(k);
            let mut last = JointVec::zeros();
            while by_sample.taken() < samples_through_tick(k, 200.0, 33.0) {
                last = by_sample.next_sample().1;
            }
            if k > 0 {
                assert_eq!(s, last, "tick {k}");
            }
        }
    }
}
