//! The paper's EMG conditioning (Section 3.1): rectify every channel, take the mean of the
//! flexor channels minus the mean of the extensor channels (`s_raw`), then average in time:
//! `s_emg(t+1) = (1 - tau) s_emg(t) + tau |s_raw(t)|`, with `s_emg(0) = 0`.

use crate::{CHANNELS, ChannelGroup, EmgParams, RawEmg};
use serde::{Deserialize, Serialize};

/// Turns raw EMG samples into the control signal `s_emg`, one sample at a time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Conditioner {
    /// Per channel, the bits of its value kept for the flexor sum and for the extensor sum: all
    /// but the sign (`|x|`) if the channel is in the set, none if not.
    keep: [[u64; 2]; CHANNELS],
    /// How many channels each set has.
    counts: [f64; 2],
    tau: f64,
    s_emg: f64,
}

/// The bits of an `f64` other than its sign: `x & ABS = |x|`.
const ABS: u64 = !(1 << 63);

impl Conditioner {
    /// A conditioner of `params`' channels at `s_emg(0) = 0`.
    pub fn new(params: &EmgParams) -> Self {
        Self::of_group(&params.group(), params.tau)
    }

    /// A conditioner of the channels of `group` at `s_emg(0) = 0`, averaging with `tau`.
    pub fn of_group(group: &ChannelGroup, tau: f64) -> Self {
        let mut keep = [[0; 2]; CHANNELS];
        let mut counts = [0.0; 2];
        for (lane, set) in [&group.flexors, &group.extensors].into_iter().enumerate() {
            // A channel listed twice counts once.
            for c in (0..CHANNELS).filter(|c| set.contains(c)) {
                keep[c][lane] = ABS;
                counts[lane] += 1.0;
            }
        }
        Self { keep, counts, tau, s_emg: 0.0 }
    }

    /// `s_raw` of one sample: mean rectified flexor activity minus mean rectified extensor activity.
    #[inline]
    pub fn s_raw(&self, raw: &RawEmg) -> f64 {
        // Each set's rectified channels summed in channel order, the two sets side by side,
        // over every channel: one outside a set adds its masked value, 0, which changes no bit
        // of a sum of rectified values (never -0), and a non-finite value there is masked too.
        let mut sums = [0.0; 2];
        for (value, keep) in raw.iter().zip(&self.keep) {
            for lane in 0..2 {
                sums[lane] += f64::from_bits(value.to_bits() & keep[lane]);
            }
        }
        sums[0] / self.counts[0] - sums[1] / self.counts[1]
    }

    /// Feeds one raw sample and returns the updated `s_emg`.
    #[inline] // into the loops over a tick's samples
    pub fn push(&mut self, raw: &RawEmg) -> f64 {
        let s_raw = self.s_raw(raw);
        if s_raw.is_finite() {
            self.s_emg = (1.0 - self.tau) * self.s_emg + self.tau * s_raw.abs();
        }
        self.s_emg
    }

    /// The current `s_emg`.
    pub fn s_emg(&self) -> f64 {
        self.s_emg
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{EmgSimParams, EmgSimulator};

    pub(crate) fn params() -> EmgParams {
        EmgParams {
            sample_rate_hz: 200.0,
            tau: 0.05,
            flexors: vec![0, 1, 2, 3],
            extensors: vec![4, 5, 6, 7],
            s_max: 1.0,
            sim: EmgSimParams {
                delay_s: 0.1,
                flexor_gain: 1.0,
                extensor_gain: 0.3,
                rest: 0.05,
                center_hz: 50.0,
                q: 0.7,
            },
        }
    }

    #[test]
    fn rectifies_and_subtracts_extensors_from_flexors() {
        let c = Conditioner::new(&params());
        let raw = [1.0, -1.0, 1.0, -1.0, 0.5, -0.5, 0.5, -0.5];
        assert_eq!(c.s_raw(&raw), 0.5);
        let raw = [0.0, 0.0, 0.0, 0.0, -0.5, 0.5, 0.5, -0.5];
        assert_eq!(c.s_raw(&raw), -0.5);
    }

    #[test]
    fn channel_sets_come_from_the_config_in_any_order() {
        let raw = [0.5, -1.5, 2.0, -0.25, 3.0, -0.75, 1.0, f64::NAN];
        let mut p = params();
        (p.flexors, p.extensors) = (vec![2, 0, 5, 2], vec![6, 1]);
        let c = Conditioner::new(&p);
        // (|0.5| + |2| + |-0.75|) / 3 - (|-1.5| + |1|) / 2, summed in channel order; the NaN
        // of channel 7, in neither set, is no part of it.
        assert_eq!(c.s_raw(&raw), (0.5 + 2.0 + 0.75) / 3.0 - (1.5 + 1.0) / 2.0);
        p.extensors.push(7);
        assert!(Conditioner::new(&p).s_raw(&raw).is_nan());
    }

    #[test]
    fn s_raw_is_the_plain_mean_difference_to_the_bit() {
        // The means as written: each set's channels in channel order, rectified, summed, divided.
        let mean = |raw: &RawEmg, set: &[usize]| {
            let in_order: Vec<usize> = (0..CHANNELS).filter(|c| set.contains(c)).collect();
            in_order.iter().map(|&c| raw[c].abs()).sum::<f64>() / in_order.len() as f64
        };
        let mut p = params();
        let mut sim = EmgSimulator::new(&p, 3);
        for sets in [(vec![0, 1, 2, 3], vec![4, 5, 6, 7]), (vec![2, 0, 5], vec![6, 1])] {
            (p.flexors, p.extensors) = sets;
            let c = Conditioner::new(&p);
            for n in 0..10_000 {
                let raw = sim.next(f64::from(n % 100) / 99.0);
                let want = mean(&raw, &p.flexors) - mean(&raw, &p.extensors);
                assert_eq!(c.s_raw(&raw).to_bits(), want.to_bits(), "{raw:?}");
            }
        }
    }

    #[test]
    fn time_average_follows_the_paper_recursion() {
        let mut c = Conditioner::new(&params());
        let raw = [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]; // s_raw = -1, |s_raw| = 1
        assert_eq!(c.push(&raw), 0.05);
        assert_eq!(c.push(&raw), 0.95 * 0.05 + 0.05);
        let mut nan = raw;
        nan[0] = f64::NAN;
        assert_eq!(c.push(&nan), 0.95 * 0.05 + 0.05, "a corrupt sample is ignored");
    }

    #[test]
    fn simulated_emg_gives_a_two_phase_signal() {
        let p = params();
        p.validate().unwrap();
        let mut sim = EmgSimulator::new(&p, 1);
        let mut c = Conditioner::new(&p);
        let mut level = |reach| {
            let mut acc = 0.0;
            for n in 0..4000 {
                let s = c.push(&sim.next(reach));
                if n >= 2000 {
                    acc += s / 2000.0;
                }
            }
            acc
        };
        let reach = level(1.0);
        let retract = level(0.0);
        // |mean rect flexor - mean rect extensor|: rectified unit band noise has mean ~0.8.
        assert!(reach > 0.6 && reach < 1.0, "reach {reach}");
        assert!(retract > 0.1 && retract < 0.35, "retract {retract}");
        assert!(reach > 2.5 * retract);
    }

    #[test]
    fn same_seed_same_samples() {
        let p = params();
        let mut a = EmgSimulator::new(&p, 5);
        let mut b = EmgSimulator::new(&p, 5);
        let mut c = EmgSimulator::new(&p, 6);
        let (x, y, z) = (a.next(0.5), b.next(0.5), c.next(0.5));
        assert_eq!(x, y);
        assert_ne!(x, z);
    }

    #[test]
    fn channel_assignment_is_validated() {
        let mut p = params();
        p.extensors = vec![3, 4];
        assert_eq!(p.validate().unwrap_err().key, "extensors");
        let mut p = params();
        p.flexors = vec![8];
        assert_eq!(p.validate().unwrap_err().key, "flexors");
        let mut p = params();
        p.tau = 0.0;
        assert_eq!(p.validate().unwrap_err().key, "tau");
    }
}
