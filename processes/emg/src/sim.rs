//! The simulated person's raw EMG: on each channel, band-limited noise whose amplitude follows
//! the intent. Reaching is a wrist flexion (the flexor channels grow active); retracting is a
//! milder extension (the extensor channels grow active, less strongly), so the conditioned
//! `|flexor - extensor|` signal is two-phase, as the paper's "clean two-phase" `s_emg` is.
//!
//! With several joints, each joint's intent drives its own group of channels; a channel in
//! more than one group carries the sum of their activity (ours: muscles over one electrode).

use crate::biquad::{BandPass, BankState, PerChannel};
use crate::{CHANNELS, ChannelGroup, EmgParams, RawEmg};
use acrl_arm::{JointVec, MAX_JOINTS};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// Generates raw EMG samples one at a time from the person's reach activation in [0, 1].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EmgSimulator {
    /// The band-pass, its input scaled from centered draws to unit-variance white noise.
    band: BandPass,
    filters: BankState,
    /// Per channel, the amplitude `rest + sum_j (reach_gain_j * reach_j + retract_gain_j *
    /// (1 - reach_j))` as `retracted + sum_j per_reach_j * reach_j`: one multiply and one add
    /// per joint, channel and sample.
    retracted: PerChannel,
    per_reach: Vec<PerChannel>,
    /// The amplitudes at the reaches `amplitude_reach`, the last ones seen: the reaches hold
    /// their levels for most samples, and then they are not computed again.
    amplitude: PerChannel,
    amplitude_reach: JointVec,
    rng: Xoshiro256PlusPlus,
}

/// `sqrt(3)` scales a uniform on [-1, 1) to unit variance.
const UNIFORM_TO_UNIT_VARIANCE: f64 = 1.732_050_807_568_877_2;

/// A draw `u` of 32 bits gives the white-noise value `(u / 2^31 - 1) * sqrt(3)`, uniform on
/// [-sqrt(3), sqrt(3)) and of unit variance, which is the centered draw `u - 2^31` times this;
/// the filter is linear, so this scale is a gain of its input, folded into its numerator.
const CENTERED_TO_WHITE: f64 = UNIFORM_TO_UNIT_VARIANCE / 2_147_483_648.0;

/// The two centered draws `u - 2^31` of the halves of one 64-bit draw, its low half first:
/// `u` with its top bit flipped, read as an `i32`, exact as an `f64`, and converted by the one
/// signed instruction baseline x86-64 has for two lanes at once.
#[inline]
fn centered_pair(bits: u64) -> [f64; 2] {
    let flipped = bits ^ 0x8000_0000_8000_0000;
    [flipped as u32 as i32, (flipped >> 32) as u32 as i32].map(f64::from)
}

impl EmgSimulator {
    /// A simulator of one joint driving `params`' channels, with its noise drawn from the
    /// stream seeded by `seed`.
    pub fn new(params: &EmgParams, seed: u64) -> Self {
        Self::with_groups(params, &[params.group()], seed)
    }

    /// A simulator of one joint per channel group (at most [`MAX_JOINTS`]), with its noise
    /// drawn from the stream seeded by `seed`.
    pub fn with_groups(params: &EmgParams, groups: &[ChannelGroup], seed: u64) -> Self {
        assert!(groups.len() <= MAX_JOINTS, "{} channel groups exceed the joint limit", groups.len());
        let sim = &params.sim;
        let gains = |set: &[usize], gain: f64| {
            let mut g = [0.0; CHANNELS];
            for &c in set {
                g[c] = gain;
            }
            g
        };
        let reach_gain: Vec<_> = groups.iter().map(|g| gains(&g.flexors, sim.flexor_gain)).collect();
        let retract_gain: Vec<_> = groups.iter().map(|g| gains(&g.extensors, sim.extensor_gain)).collect();
        let band = BandPass::new(sim.center_hz, sim.q, params.sample_rate_hz);
        Self {
            band: band.with_input_gain(CENTERED_TO_WHITE),
            filters: BankState::default(),
            retracted: PerChannel(std::array::from_fn(|c| {
                retract_gain.iter().fold(sim.rest, |sum, g| sum + g[c])
            })),
            per_reach: reach_gain
                .iter()
                .zip(&retract_gain)
                .map(|(reach, retract)| PerChannel(std::array::from_fn(|c| reach[c] - retract[c])))
                .collect(),
            amplitude: PerChannel::default(),
            amplitude_reach: JointVec::from_element(f64::NAN),
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        }
    }

    /// The next sample of one joint, given how far the person is into the reach (1) or the
    /// retract (0).
    pub fn next(&mut self, reach: f64) -> RawEmg {
        let mut reaches = JointVec::zeros();
        reaches[0] = reach;
        self.next_joints(&reaches)
    }

    /// The next sample, given each joint's reach (the lanes past the simulator's joints are
    /// not read).
    pub fn next_joints(&mut self, reaches: &JointVec) -> RawEmg {
        // Uniform white noise (as centered draws, scaled by the filter): one 64-bit draw for
        // two channels.
        let mut centered = [0.0; CHANNELS];
        for pair in centered.chunks_exact_mut(2) {
            pair.copy_from_slice(&centered_pair(self.rng.next_u64()));
        }
        let band = self.band.apply_bank(&mut self.filters, &centered);
        let joints = self.per_reach.len();
        // Not equal to the NaN it starts with, so the first sample computes them.
        let changed = (0..joints).any(|j| reaches[j].clamp(0.0, 1.0) != self.amplitude_reach[j]);
        if changed {
            for c in 0..CHANNELS {
                self.amplitude.0[c] = self.retracted.0[c];
            }
            for (j, per_reach) in self.per_reach.iter().enumerate() {
                let reach = reaches[j].clamp(0.0, 1.0);
                for c in 0..CHANNELS {
                    self.amplitude.0[c] += per_reach.0[c] * reach;
                }
                self.amplitude_reach[j] = reach;
            }
        }
        std::array::from_fn(|c| band[c] * self.amplitude.0[c])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conditioner::tests::params;

    #[test]
    fn centered_draws_are_exact() {
        let halves = [0, 1, 0x7fff_ffff, 0x8000_0000, 0x8000_0001, u32::MAX, 0x1234_5678, 0xdead_beef];
        for bits in halves.iter().flat_map(|&lo| halves.map(|hi| u64::from(hi) << 32 | u64::from(lo))) {
            let want = [bits as u32, (bits >> 32) as u32].map(|u| f64::from(u) - 2_147_483_648.0);
            assert_eq!(centered_pair(bits), want, "{bits:#x}");
        }
    }

    #[test]
    fn each_joint_drives_its_own_channels() {
        let p = params();
        let groups = [
            ChannelGroup { flexors: vec![0, 1], extensors: vec![4, 5] },
            ChannelGroup { flexors: vec![2, 3], extensors: vec![6, 7] },
        ];
        let mut sim = EmgSimulator::with_groups(&p, &groups, 9);
        let mut reaches = JointVec::zeros();
        (reaches[0], reaches[1]) = (1.0, 0.0);
        let mut power = [0.0; CHANNELS];
        for _ in 0..20_000 {
            let raw = sim.next_joints(&reaches);
            for c in 0..CHANNELS {
                power[c] += raw[c] * raw[c] / 20_000.0;
            }
        }
        let rms = power.map(f64::sqrt);
        // Joint 0 reached: its flexors carry the flexor gain, its extensors rest. Joint 1
        // retracted: its extensors carry the extensor gain, its flexors rest.
        let near = |got: f64, want: f64| (got - want).abs() < 0.05 * want + 0.01;
        for (c, want) in
            [(0, 1.05), (1, 1.05), (4, 0.05), (5, 0.05), (2, 0.05), (3, 0.05), (6, 0.35), (7, 0.35)]
        {
            assert!(near(rms[c], want), "channel {c}: rms {} not {want}", rms[c]);
        }
    }

    #[test]
    fn one_group_is_the_one_joint_simulator_to_the_bit() {
        let p = params();
        let mut one = EmgSimulator::new(&p, 4);
        let mut grouped = EmgSimulator::with_groups(&p, &[p.group()], 4);
        for n in 0..5000 {
            let reach = 0.5 - 0.5 * (n as f64 / 70.0).cos();
            let mut r = JointVec::zeros();
            r[0] = reach;
            assert_eq!(one.next(reach), grouped.next_joints(&r), "sample {n}");
        }
    }

    #[test]
    fn samples_are_the_direct_model_to_rounding() {
        // The model as stated: unit-variance uniform noise `(u / 2^31 - 1) sqrt(3)` through the
        // normalized band-pass, times `rest + reach_gain reach + retract_gain (1 - reach)`.
        let p = params();
        let mut sim = EmgSimulator::new(&p, 7);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let band = BandPass::new(p.sim.center_hz, p.sim.q, p.sample_rate_hz);
        let mut filters = BankState::default();
        let gain = |set: &[usize], g: f64, c: usize| if set.contains(&c) { g } else { 0.0 };
        for n in 0..20_000 {
            let reach = 0.5 - 0.5 * (n as f64 / 300.0).cos();
            let mut white = [0.0; CHANNELS];
            for pair in white.chunks_exact_mut(2) {
                let bits = rng.next_u64();
                for (w, u) in pair.iter_mut().zip([bits as u32, (bits >> 32) as u32]) {
                    *w = (f64::from(u) / 2_147_483_648.0 - 1.0) * UNIFORM_TO_UNIT_VARIANCE;
                }
            }
            let y = band.apply_bank(&mut filters, &white);
            let got = sim.next(reach);
            for c in 0..CHANNELS {
                let amplitude = p.sim.rest
                    + gain(&p.flexors, p.sim.flexor_gain, c) * reach
                    + gain(&p.extensors, p.sim.extensor_gain, c) * (1.0 - reach);
                let want = y[c] * amplitude;
                assert!((got[c] - want).abs() <= 1e-14 * (1.0 + want.abs()), "sample {n} channel {c}");
            }
        }
    }
}
