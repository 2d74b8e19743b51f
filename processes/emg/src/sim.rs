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
    band: BandPass,
    filters: BankState,
    /// Per channel, the amplitude is `rest + reach_gain * reach + retract_gain * (1 - reach)`.
    reach_gain: PerChannel,
    retract_gain: PerChannel,
    rest: f64,
    rng: Xoshiro256PlusPlus,
}

/// `sqrt(3)` scales a uniform on [-1, 1) to unit variance.
const UNIFORM_TO_UNIT_VARIANCE: f64 = 1.732_050_807_568_877_2;

/// A draw `u` of 32 bits is `u / 2^31 - 1`, uniform on [-1, 1), times `sqrt(3)`. That is
/// `(u - 2^31) * (sqrt(3) / 2^31)`, and `u - 2^31` is `u` with its top bit flipped read as an
/// `i32`: every step is exact but the one rounding of the product, so this gives the same
/// bits, with the signed conversion baseline x86-64 has for two lanes at once.
const I32_TO_WHITE: f64 = UNIFORM_TO_UNIT_VARIANCE / 2_147_483_648.0;

/// The two white-noise values of one 64-bit draw, its low half first.
#[inline]
fn white_pair(bits: u64) -> [f64; 2] {
    let flipped = bits ^ 0x8000_0000_8000_0000;
    [flipped as u32 as i32, (flipped >> 32) as u32 as i32].map(|i| f64::from(i) * I32_TO_WHITE)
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
        Self {
            band: BandPass::new(sim.center_hz, sim.q, params.sample_rate_hz),
            filters: BankState::default(),
            reach_gain: PerChannel(reach_gain),
            retract_gain: PerChannel(retract_gain),
            rest: sim.rest,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        }
    }

    /// The next sample, given how far the person is into the reach (1) or the retract (0).
    pub fn next(&mut self, reach: f64) -> RawEmg {
        let reach = reach.clamp(0.0, 1.0);
        // White noise, uniform and of unit variance: one 64-bit draw for two channels.
        let mut white = [0.0; CHANNELS];
        for pair in white.chunks_exact_mut(2) {
            pair.copy_from_slice(&white_pair(self.rng.next_u64()));
        }
        let band = self.band.apply_bank(&mut self.filters, &white);
        let mut raw = [0.0; CHANNELS];
        for c in 0..CHANNELS {
            let amplitude = self.rest + self.reach_gain.0[c] * reach + self.retract_gain.0[c] * (1.0 - reach);
            raw[c] = band[c] * amplitude;
        }
        raw
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn white_noise_is_each_half_over_2_to_the_31_minus_1_times_sqrt_3() {
        let direct = |u: u32| (f64::from(u) / 2_147_483_648.0 - 1.0) * UNIFORM_TO_UNIT_VARIANCE;
        let halves = [0, 1, 0x7fff_ffff, 0x8000_0000, 0x8000_0001, u32::MAX, 0x1234_5678, 0xdead_beef];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let drawn = (0..10_000).map(|_| rng.next_u64());
        for bits in
            halves.iter().flat_map(|&lo| halves.map(|hi| u64::from(hi) << 32 | u64::from(lo))).chain(drawn)
        {
            let want = [direct(bits as u32), direct((bits >> 32) as u32)];
            assert_eq!(white_pair(bits).map(f64::to_bits), want.map(f64::to_bits), "{bits:#x}");
        }
        assert_eq!(white_pair(0x8000_0000_0000_0000), [-UNIFORM_TO_UNIT_VARIANCE, 0.0]);
    }
}
