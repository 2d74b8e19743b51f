//! The ideal joint of the simulated robot (Section 4): each tick's angular increment is clipped
//! to `[-max_step, max_step]`, and an increment that would leave the joint's range is clipped
//! to it.

use crate::ArmParams;
use serde::{Deserialize, Serialize};

/// A joint that goes exactly where it is sent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    theta: f64,
    theta_min: f64,
    theta_max: f64,
    max_step: f64,
}

impl Joint {
    /// The joint at `theta_0`.
    pub fn new(p: &ArmParams) -> Self {
        Self { theta: p.theta_0, theta_min: p.theta_min, theta_max: p.theta_max, max_step: p.max_step }
    }

    /// The commanded angle for the increment `a` from `theta`: `a` clipped to the step limit,
    /// the sum clipped to the joint range. A non-finite `a` moves nothing.
    pub fn command(&self, theta: f64, a: f64) -> f64 {
        let a = if a.is_finite() { a.clamp(-self.max_step, self.max_step) } else { 0.0 };
        (theta + a).clamp(self.theta_min, self.theta_max)
    }

    /// Applies the increment `a` and returns the new angle.
    pub fn apply(&mut self, a: f64) -> f64 {
        self.theta = self.command(self.theta, a);
        self.theta
    }

    /// The current angle.
    pub fn theta(&self) -> f64 {
        self.theta
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PhysicalParams;

    pub(crate) fn params() -> ArmParams {
        ArmParams {
            theta_min: 0.0349,
            theta_max: 1.5446,
            max_step: 0.05,
            theta_0: 0.5,
            physical: false,
            physics: PhysicalParams { stiffness: 0.5, inertia: 0.3, jitter: 0.002, backlash: 0.01 },
            three_link: crate::ThreeLinkParams::default(),
        }
    }

    #[test]
    fn actions_are_clipped_to_the_step_and_the_range() {
        let mut j = Joint::new(&params());
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(j.apply(0.02), 0.52));
        assert!(close(j.apply(1.0), 0.57));
        assert!(close(j.apply(-1.0), 0.52));
        assert!(close(j.apply(f64::NAN), 0.52));
        for _ in 0..100 {
            j.apply(1.0);
        }
        assert_eq!(j.theta(), 1.5446);
        for _ in 0..100 {
            j.apply(-0.05);
        }
        assert_eq!(j.theta(), 0.0349);
    }

    #[test]
    fn reversed_limits_and_bad_start_are_refused() {
        let mut p = params();
        p.theta_min = 2.0;
        assert_eq!(p.validate().unwrap_err().key, "theta_max");
        let mut p = params();
        p.theta_0 = 3.0;
        assert_eq!(p.validate().unwrap_err().key, "theta_0");
        let mut p = params();
        p.max_step = 0.0;
        assert_eq!(p.validate().unwrap_err().key, "max_step");
    }
}
