//! The simulated person's intent behind each EMG sample: how far into the reach they are,
//! following the demonstrated target trajectory a little late.

use crate::EmgParams;
use acrl_arm::{Trajectory, TrajectoryParams};
use serde::{Deserialize, Serialize};

/// The simulated person's intent, sample by sample: how far into the reach they are when EMG
/// sample `n` is taken (at `n / rate_hz` seconds), following the demonstration `delay_s` late.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Intent {
    traj: Trajectory,
    rate_hz: f64,
    delay_s: f64,
    /// The hold last found, so that the samples in it (most samples) take its level at once.
    hold: Hold,
}

/// A level the demonstration holds over the times `[from, until)`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct Hold {
    from: f64,
    until: f64,
    level: f64,
}

impl Intent {
    /// The intent behind samples taken at `rate_hz` by a person `delay_s` behind `target`.
    pub fn new(target: &TrajectoryParams, rate_hz: f64, delay_s: f64) -> Self {
        let none = Hold { from: f64::INFINITY, until: f64::NEG_INFINITY, level: 0.0 };
        Self { traj: Trajectory::new(target), rate_hz, delay_s, hold: none }
    }

    /// The intent behind EMG of `emg`'s rate and delay following `target`.
    pub fn of_target(target: &TrajectoryParams, emg: &EmgParams) -> Self {
        Self::new(target, emg.sample_rate_hz, emg.sim.delay_s)
    }

    /// The reach (0 retracted, 1 reached) when sample `n` is taken: the trajectory's, to the bit.
    #[inline]
    pub fn reach(&mut self, n: u64) -> f64 {
        // A sample index is far below 2^63, and signed integers convert in one instruction on
        // baseline x86-64 (unsigned ones take five): the same time to the bit.
        let t = n as i64 as f64 / self.rate_hz - self.delay_s;
        let hold = self.hold;
        if hold.from <= t && t < hold.until {
            return hold.level;
        }
        let (reach, until) = self.traj.reach_held_until(t);
        if let Some(until) = until {
            self.hold = Hold { from: t, until, level: reach };
        }
        reach
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_intent_of_sample_n_is_the_demonstration_delay_late() {
        // The paper configuration's demonstration.
        let paper = TrajectoryParams { low: 0.5, high: 1.1, period_s: 12.0, transition_s: 1.0, phase_s: 0.0 };
        let mut quick = paper.clone();
        (quick.period_s, quick.transition_s) = (0.37, 0.05);
        let mut jump = paper.clone();
        jump.transition_s = 0.0;
        for (target, rate, delay) in [(paper.clone(), 200.0, 0.1), (quick, 1000.0, 0.013), (jump, 33.0, 0.0)]
        {
            let (mut intent, traj) = (Intent::new(&target, rate, delay), Trajectory::new(&target));
            let direct = |n: u64| traj.reach(n as f64 / rate - delay);
            // Sample after sample, as the trial and the emg role take them, then out of order.
            let in_order = 0..200_000;
            let scattered = (0..20_000u64).map(|i| i.wrapping_mul(0x9e37_79b9_7f4a_7c15) % (1 << 40));
            for n in in_order.chain(scattered).chain([0, 1 << 53, 5, 4, 3]) {
                assert_eq!(intent.reach(n).to_bits(), direct(n).to_bits(), "sample {n}");
            }
        }
        assert_eq!(
            Intent::new(&paper, 200.0, 0.1).reach(0),
            0.0,
            "retracted before the demonstration starts"
        );
    }
}
