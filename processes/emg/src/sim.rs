//! The simulated person's raw EMG: on each channel, band-limited noise whose amplitude follows
//! the intent. Reaching is a wrist flexion (the flexor channels grow active); retracting is a
//! milder extension (the extensor channels grow active, less strongly), so the conditioned
//! `|flexor - extensor|` signal is two-phase, as the paper's "clean two-phase" `s_emg` is.

use crate::biquad::{BandPass, BankState, PerChannel};
use crate::{CHANNELS, EmgParams, RawEmg};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// Generates raw EMG samples one at a time from the person's reach activation in [0, 1].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EmgSimulator {
    /// The band-pass, its input scaled from centered draws to unit-variance white noise.
    band: BandPass,
    filters: BankState,
    /// Per channel, the amplitude `rest + reach_gain * reach + retract_gain * (1 - reach)` as
    /// `retracted + per_reach * reach`: one multiply and one add per channel and sample.
    retracted: PerChannel,
    per_reach: PerChannel,
    /// The amplitudes at the reach `amplitude_reach`, the last one seen: the reach holds its
    /// level for most samples, and then they are not computed again.
    amplitude: PerChannel,
    amplitude_reach: f64,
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
    /// A simulator with its noise drawn from the stream seeded by `seed`.
    pub fn new(params: &EmgParams, seed: u64) -> Self {
        let sim = &params.sim;
        let mut reach_gain = [0.0; CHANNELS];
        let mut retract_gain = [0.0; CHANNELS];
        for &c in &params.flexors {
            reach_gain[c] = sim.flexor_gain;
        }
        for &c in &params.extensors {
            retract_gain[c] = sim.extensor_gain;
        }
        let band = BandPass::new(sim.center_hz, sim.q, params.sample_rate_hz);
        Self {
            band: band.with_input_gain(CENTERED_TO_WHITE),
            filters: BankState::default(),
            retracted: PerChannel(std::array::from_fn(|c| sim.rest + retract_gain[c])),
            per_reach: PerChannel(std::array::from_fn(|c| reach_gain[c] - retract_gain[c])),
            amplitude: PerChannel::default(),
            amplitude_reach: f64::NAN,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        }
    }

    /// The next sample, given how far the person is into the reach (1) or the retract (0).
    pub fn next(&mut self, reach: f64) -> RawEmg {
        let reach = reach.clamp(0.0, 1.0);
        // Uniform white noise (as centered draws, scaled by the filter): one 64-bit draw for
        // two channels.
        let mut centered = [0.0; CHANNELS];
        for pair in centered.chunks_exact_mut(2) {
            pair.copy_from_slice(&centered_pair(self.rng.next_u64()));
        }
        let band = self.band.apply_bank(&mut self.filters, &centered);
        // Not equal to the NaN it starts with, so the first sample computes them.
        if reach != self.amplitude_reach {
            for c in 0..CHANNELS {
                self.amplitude.0[c] = self.retracted.0[c] + self.per_reach.0[c] * reach;
            }
            self.amplitude_reach = reach;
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
