//! EMG acquisition from the simulated person: their intent, the raw 8-channel EMG it gives and
//! the conditioning into `s_emg`, sample by sample. The in-process trial and the emg role both
//! take their EMG through it, so the two can differ only in transport.

use crate::{Conditioner, EmgParams, EmgSimulator, Intent, RawEmg, samples_through_tick};
use serde::{Deserialize, Serialize};

/// The simulated person's EMG, taken and conditioned in order.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EmgAcquisition {
    intent: Intent,
    sim: EmgSimulator,
    conditioner: Conditioner,
    /// The samples per second and the ticks per second.
    emg_rate: f64,
    tick_rate: f64,
    /// Samples taken so far.
    taken: u64,
}

impl EmgAcquisition {
    /// The EMG of a person with `intent`, at `emg`'s rate, the control loop ticking at
    /// `tick_rate` Hz; `seed` seeds the simulator's noise.
    pub fn new(emg: &EmgParams, intent: Intent, tick_rate: f64, seed: u64) -> Self {
        Self {
            intent,
            sim: EmgSimulator::new(emg, seed),
            conditioner: Conditioner::new(emg),
            emg_rate: emg.sample_rate_hz,
            tick_rate,
            taken: 0,
        }
    }

    /// Takes the samples through tick `k`'s sensing time and returns `s_emg` then.
    #[inline(always)] // into the tick: it is the in-process trial's hottest call
    pub fn through_tick(&mut self, k: u64) -> f64 {
        let until = samples_through_tick(k, self.emg_rate, self.tick_rate);
        for n in self.taken..until {
            self.conditioner.push(&self.sim.next(self.intent.reach(n)));
        }
        self.taken = self.taken.max(until);
        self.conditioner.s_emg()
    }

    /// Takes the next sample: its raw channels and `s_emg` after it.
    pub fn next_sample(&mut self) -> (RawEmg, f64) {
        let raw = self.sim.next(self.intent.reach(self.taken));
        let s_emg = self.conditioner.push(&raw);
        self.taken += 1;
        (raw, s_emg)
    }

    /// Conditions `raw`, the next sample of a device or a recording, in place of a simulated one.
    pub fn condition(&mut self, raw: &RawEmg) -> f64 {
        let s_emg = self.conditioner.push(raw);
        self.taken += 1;
        s_emg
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
