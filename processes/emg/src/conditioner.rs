//! The paper's EMG conditioning (Section 3.1): rectify every channel, take the mean of the
//! flexor channels minus the mean of the extensor channels (`s_raw`), then average in time:
//! `s_emg(t+1) = (1 - tau) s_emg(t) + tau |s_raw(t)|`, with `s_emg(0) = 0`.

use crate::{CHANNELS, EmgParams, RawEmg};
use serde::{Deserialize, Serialize};

/// Turns raw EMG samples into the control signal `s_emg`, one sample at a time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Conditioner {
    flexors: ChannelSet,
    extensors: ChannelSet,
    tau: f64,
    s_emg: f64,
}

/// A set of channels, in channel order (so the sums over it are the same to the bit however
/// the configuration lists them).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct ChannelSet {
    channels: [u8; CHANNELS],
    len: u8,
}

impl ChannelSet {
    fn new(set: &[usize]) -> Self {
        let mut channels = [0u8; CHANNELS];
        let mut sorted: Vec<usize> = set.iter().copied().filter(|&c| c < CHANNELS).collect();
        sorted.sort_unstable();
        sorted.dedup();
        for (slot, c) in channels.iter_mut().zip(&sorted) {
            *slot = *c as u8;
        }
        Self { channels, len: sorted.len() as u8 }
    }

    /// The mean rectified activity of the set's channels.
    #[inline]
    fn mean_rectified(&self, raw: &RawEmg) -> f64 {
        let set = &self.channels[..usize::from(self.len)];
        let sum: f64 = set.iter().map(|&c| raw[usize::from(c)].abs()).fold(0.0, |acc, r| acc + r);
        sum / f64::from(self.len)
    }
}

impl Conditioner {
    /// A conditioner at `s_emg(0) = 0`.
    pub fn new(params: &EmgParams) -> Self {
        Self {
            flexors: ChannelSet::new(&params.flexors),
            extensors: ChannelSet::new(&params.extensors),
            tau: params.tau,
            s_emg: 0.0,
        }
    }

    /// `s_raw` of one sample: mean rectified flexor activity minus mean rectified extensor activity.
    pub fn s_raw(&self, raw: &RawEmg) -> f64 {
        self.flexors.mean_rectified(raw) - self.extensors.mean_rectified(raw)
    }

    /// Feeds one raw sample and returns the updated `s_emg`.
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
mod tests {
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
