//! The human reward of Section 4: "the reward signal on each time step following delivery was
//! set to a decayed trace of the reward of the previous step, `r_{t+1} = 0.01 r_t + r_h`", which
//! smears feedback given on the second time scale over the fast control ticks.

use serde::{Deserialize, Serialize};

/// The decayed trace of the key presses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct HumanTrace {
    r: f64,
}

impl HumanTrace {
    /// Advances one tick with `r_h`, the sum of the presses delivered at this tick (0 if none),
    /// and returns the human reward of the tick.
    pub fn tick(&mut self, decay: f64, r_h: f64) -> f64 {
        let r_h = if r_h.is_finite() { r_h } else { 0.0 };
        self.r = decay * self.r + r_h;
        self.r
    }

    /// The human reward of the last tick.
    pub fn value(&self) -> f64 {
        self.r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_press_decays_geometrically() {
        let mut h = HumanTrace::default();
        assert_eq!(h.tick(0.01, 1.0), 1.0);
        assert_eq!(h.tick(0.01, 0.0), 0.01);
        assert_eq!(h.tick(0.01, -0.5), 0.01 * 0.01 - 0.5);
        assert_eq!(h.tick(0.01, f64::NAN), 0.01 * (0.01 * 0.01 - 0.5));
    }

    #[test]
    fn a_decay_of_zero_gives_each_tick_its_raw_presses() {
        let mut h = HumanTrace::default();
        for r_h in [1.0, 0.0, -0.5, -0.5, 0.0, 1.5, 0.0] {
            assert_eq!(h.tick(0.0, r_h).to_bits(), r_h.to_bits(), "{r_h}");
        }
    }
}
