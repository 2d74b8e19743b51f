//! The EMG side of the state: raw 8-channel EMG (simulated here; a Myo armband on hardware)
//! and the paper's conditioning into the control signal `s_emg` (Section 3.1), one per joint
//! when several joints are driven, each from its own group of channels.
//!
//! Pure: no IPC, no clock, no I/O. Time is the sample index at the EMG rate; which samples
//! belong to which control tick is [`samples_through_tick`], a pure function of the two rates,
//! so the multi-process pipeline and the in-process experiment cut the stream identically.

mod acquisition;
mod biquad;
mod conditioner;
mod intent;
mod params;
mod sim;

pub use acquisition::EmgAcquisition;
pub use conditioner::Conditioner;
pub use intent::Intent;
pub use params::{ChannelGroup, EmgParams, EmgParamsError, EmgSimParams};
pub use sim::EmgSimulator;

/// The Myo armband's channel count, used everywhere a raw EMG sample is carried.
pub const CHANNELS: usize = 8;

/// One raw EMG sample: one value per channel.
pub type RawEmg = [f64; CHANNELS];

/// The number of EMG samples taken by the time tick `tick` senses: sample `n` is taken at
/// `n / emg_rate_hz` seconds, tick `k` senses at `k / control_rate_hz`, so the state of tick `k`
/// holds the samples `0..=floor(k * emg_rate_hz / control_rate_hz)`.
pub fn samples_through_tick(tick: u64, emg_rate_hz: f64, control_rate_hz: f64) -> u64 {
    // Non-negative, so the cast is the floor. Signed casts, one instruction each on baseline
    // x86-64 (unsigned ones take several), are the same below 2^63.
    (tick as i64 as f64 * emg_rate_hz / control_rate_hz) as i64 as u64 + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_partition_the_sample_stream() {
        // 200 Hz EMG at a 33 Hz control rate: 6 or 7 new samples per tick, none lost or repeated.
        assert_eq!(samples_through_tick(0, 200.0, 33.0), 1, "the sample taken at t = 0");
        let mut prev = 1;
        for k in 1..3300 {
            let n = samples_through_tick(k, 200.0, 33.0);
            assert!((6..=7).contains(&(n - prev)), "tick {k}: {}", n - prev);
            prev = n;
        }
        // Tick 33 senses at t = 1 s exactly, when sample 200 is taken.
        assert_eq!(samples_through_tick(33, 200.0, 33.0), 201);
        assert_eq!(samples_through_tick(3300, 200.0, 33.0), 20_001);
    }
}
