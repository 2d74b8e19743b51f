//! A second-order band-pass filter (the RBJ audio-cookbook biquad) that shapes white noise into
//! band-limited noise, as surface EMG is.

use crate::CHANNELS;
use serde::{Deserialize, Serialize};

/// Filter coefficients, normalized so that unit-variance white noise in gives unit-variance
/// band-limited noise out. A band-pass has `b1 = 0` and `b2 = -b0`, exactly (the two are the
/// same quotient with opposite signs, scaled alike), so neither is stored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BandPass {
    b0: f64,
    a1: f64,
    a2: f64,
}

/// The filter's memory (transposed direct form II), kept negated: `n1 = -z1`, `n2 = -z2`.
///
/// With `b2 = -b0`, the negated form needs one product `b0 x` per sample where the plain
/// form takes `b0 x` and `b2 x`, and gives the same output to the bit: IEEE rounding is
/// symmetric, so `-(p + q) = (-p) + (-q)` and `(-b0) x = -(b0 x)` exactly.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BiquadState {
    n1: f64,
    n2: f64,
}

/// The memories of one filter per EMG channel, laid out so that all channels filter in one
/// vector operation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BankState {
    n1: PerChannel,
    n2: PerChannel,
}

/// One value per channel, on a 16-byte boundary so that two-lane vector operations take their
/// operands straight from memory.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[repr(align(16))]
pub struct PerChannel(pub [f64; CHANNELS]);

impl BandPass {
    /// A band-pass centred on `center_hz` with quality `q` at sample rate `rate_hz`.
    pub fn new(center_hz: f64, q: f64, rate_hz: f64) -> Self {
        let w0 = 2.0 * std::f64::consts::PI * center_hz / rate_hz;
        let alpha = w0.sin() / (2.0 * q);
        let a0 = 1.0 + alpha;
        let mut f = Self { b0: alpha / a0, a1: -2.0 * w0.cos() / a0, a2: (1.0 - alpha) / a0 };
        // White-noise power gain = sum of the squared impulse response.
        let mut s = BiquadState::default();
        let mut gain = 0.0;
        for n in 0..4096 {
            let y = f.apply(&mut s, if n == 0 { 1.0 } else { 0.0 });
            gain += y * y;
        }
        f.b0 *= 1.0 / gain.sqrt();
        f
    }

    /// The same filter with its input scaled by `gain` first (the filter is linear, so the
    /// scale moves into the numerator and costs nothing per sample).
    pub fn with_input_gain(mut self, gain: f64) -> Self {
        self.b0 *= gain;
        self
    }

    /// Filters one input sample on each channel.
    pub fn apply_bank(&self, s: &mut BankState, x: &[f64; CHANNELS]) -> [f64; CHANNELS] {
        let mut y = [0.0; CHANNELS];
        for c in 0..CHANNELS {
            let bx = self.b0 * x[c];
            y[c] = bx - s.n1.0[c];
            s.n1.0[c] = self.a1 * y[c] + s.n2.0[c];
            s.n2.0[c] = bx + self.a2 * y[c];
        }
        y
    }

    /// Filters one input sample: `y = b0 x + z1`, `z1 <- z2 - a1 y`, `z2 <- b2 x - a2 y`.
    pub fn apply(&self, s: &mut BiquadState, x: f64) -> f64 {
        let bx = self.b0 * x;
        let y = bx - s.n1;
        s.n1 = self.a1 * y + s.n2;
        s.n2 = bx + self.a2 * y;
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_noise_in_unit_noise_out_and_no_dc() {
        let f = BandPass::new(50.0, 0.7, 200.0);
        let mut s = BiquadState::default();
        let mut state = 99u64;
        let (mut sum, mut sq) = (0.0, 0.0);
        let n = 200_000;
        for _ in 0..n {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64; // [0, 1)
            let y = f.apply(&mut s, (u - 0.5) * 12f64.sqrt());
            sum += y;
            sq += y * y;
        }
        let mean = sum / n as f64;
        let sd = (sq / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((sd - 1.0).abs() < 0.02, "sd {sd}");
    }

    #[test]
    fn the_negated_form_is_the_plain_form_to_the_bit() {
        let f = BandPass::new(50.0, 0.7, 200.0).with_input_gain(0.37);
        let (b0, b2, a1, a2) = (f.b0, -f.b0, f.a1, f.a2);
        let (mut z1, mut z2) = (0.0, 0.0);
        let mut s = BiquadState::default();
        let mut state = 7u64;
        for _ in 0..100_000 {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let x = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            // Transposed direct form II, as written.
            let y = b0 * x + z1;
            z1 = -a1 * y + z2;
            z2 = b2 * x - a2 * y;
            assert_eq!(f.apply(&mut s, x).to_bits(), y.to_bits());
        }
    }

    #[test]
    fn the_bank_filters_each_channel_like_a_single_filter() {
        let f = BandPass::new(50.0, 0.7, 200.0);
        let mut bank = BankState::default();
        let mut single = [BiquadState::default(); CHANNELS];
        for n in 0..100 {
            let x: [f64; CHANNELS] = std::array::from_fn(|c| ((n * (c + 1)) % 7) as f64 - 3.0);
            let y = f.apply_bank(&mut bank, &x);
            for c in 0..CHANNELS {
                assert_eq!(y[c], f.apply(&mut single[c], x[c]));
            }
        }
    }
}
