//! The paper's performance measure (Section 4): the mean absolute angle error between target
//! and joint, over all steps, the last 10k and the last 5k; with several joints, per joint and
//! for the whole arm (the mean of the joints' MAEs, ours: the paper has one joint).

use crate::JointVec;
use serde::{Deserialize, Serialize};

/// The three MAEs of a run, in radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mae {
    /// Over every step.
    pub mae_all: f64,
    /// Over the last 10,000 steps (all of them in a shorter run).
    pub mae_last10k: f64,
    /// Over the last 5,000 steps (all of them in a shorter run).
    pub mae_last5k: f64,
}

/// Accumulates `|theta - target|` over a run of known length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackingError {
    steps: u64,
    recorded: u64,
    sum_all: f64,
    sum_last10k: f64,
    sum_last5k: f64,
}

impl TrackingError {
    /// A meter for a run of `steps` ticks.
    pub fn new(steps: u64) -> Self {
        Self { steps, recorded: 0, sum_all: 0.0, sum_last10k: 0.0, sum_last5k: 0.0 }
    }

    /// Records the error of tick `k` (ticks are recorded in order, each once).
    pub fn record(&mut self, k: u64, error: f64) {
        let e = error.abs();
        self.sum_all += e;
        if k + 10_000 >= self.steps {
            self.sum_last10k += e;
        }
        if k + 5_000 >= self.steps {
            self.sum_last5k += e;
        }
        self.recorded += 1;
    }

    /// Ticks recorded so far.
    pub fn recorded(&self) -> u64 {
        self.recorded
    }

    /// The MAEs of the ticks recorded, each window as long as the run allows.
    pub fn mae(&self) -> Mae {
        let n = self.recorded.max(1) as f64;
        let window = |w: u64| self.steps.min(w).max(1) as f64;
        Mae {
            mae_all: self.sum_all / n,
            mae_last10k: self.sum_last10k / window(10_000),
            mae_last5k: self.sum_last5k / window(5_000),
        }
    }
}

impl Mae {
    /// The whole arm's MAEs: the mean of the joints' (one joint's own, to the bit).
    pub fn mean_of(joints: &[Mae]) -> Mae {
        let mean = |f: fn(&Mae) -> f64| {
            let mut values = joints.iter().map(f);
            let first = values.next().unwrap_or(0.0);
            values.fold(first, |s, v| s + v) / joints.len().max(1) as f64
        };
        Mae {
            mae_all: mean(|m| m.mae_all),
            mae_last10k: mean(|m| m.mae_last10k),
            mae_last5k: mean(|m| m.mae_last5k),
        }
    }
}

/// The tracking error of every joint of an arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmTracking {
    joints: Vec<TrackingError>,
}

impl ArmTracking {
    /// A meter for `joints` joints over a run of `steps` ticks.
    pub fn new(joints: usize, steps: u64) -> Self {
        Self { joints: vec![TrackingError::new(steps); joints] }
    }

    /// Records each joint's error `theta - target` of tick `k`.
    pub fn record(&mut self, k: u64, error: &JointVec) {
        for (t, &e) in self.joints.iter_mut().zip(error.iter()) {
            t.record(k, e);
        }
    }

    /// Each joint's MAEs.
    pub fn per_joint(&self) -> Vec<Mae> {
        self.joints.iter().map(TrackingError::mae).collect()
    }

    /// The whole arm's MAEs (see [`Mae::mean_of`]).
    pub fn mae(&self) -> Mae {
        Mae::mean_of(&self.per_joint())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_cover_the_last_steps() {
        let mut t = TrackingError::new(20_000);
        for k in 0..20_000 {
            t.record(k, if k < 15_000 { 1.0 } else { -0.5 });
        }
        let m = t.mae();
        assert_eq!(m.mae_last5k, 0.5);
        assert_eq!(m.mae_last10k, 0.75);
        assert_eq!(m.mae_all, (15_000.0 + 2_500.0) / 20_000.0);
    }

    #[test]
    fn the_arm_mae_is_the_mean_of_the_joints_and_one_joint_its_own() {
        let mut one = TrackingError::new(300);
        let mut arm = ArmTracking::new(1, 300);
        let mut two = ArmTracking::new(2, 300);
        for k in 0..300 {
            let e = ((k * 13) % 7) as f64 / 70.0 - 0.04;
            one.record(k, e);
            let mut v = JointVec::zeros();
            (v[0], v[1]) = (e, 2.0 * e);
            arm.record(k, &v);
            two.record(k, &v);
        }
        assert_eq!(arm.mae(), one.mae(), "to the bit");
        let (m, j) = (two.mae(), two.per_joint());
        assert!((m.mae_all - (j[0].mae_all + j[1].mae_all) / 2.0).abs() < 1e-15);
        assert!((j[1].mae_last5k - 2.0 * j[0].mae_last5k).abs() < 1e-12);
    }

    #[test]
    fn short_runs_use_every_step_in_each_window() {
        let mut t = TrackingError::new(100);
        for k in 0..100 {
            t.record(k, 0.2);
        }
        let m = t.mae();
        assert!((m.mae_last5k - 0.2).abs() < 1e-12 && (m.mae_last10k - 0.2).abs() < 1e-12);
    }
}
