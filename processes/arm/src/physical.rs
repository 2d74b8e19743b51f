//! A joint with the imperfections the paper blames for the gap between the simulated and the
//! physical robot (Section 6): motor lag and inertia (the shaft follows the command through a
//! damped spring), backlash (a dead band in the gear train) and jitter (noise on the shaft and
//! on the angle sensor).

use crate::{ArmParams, Joint};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// The physical joint: commanded like [`Joint`], moving like a motor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhysicalJoint {
    ideal: Joint,
    motor: f64,
    velocity: f64,
    shaft: f64,
    sensed: f64,
    stiffness: f64,
    inertia: f64,
    jitter: f64,
    backlash: f64,
    rng: Xoshiro256PlusPlus,
}

impl PhysicalJoint {
    /// The joint at rest at `theta_0`, its noise drawn from the stream seeded by `seed`.
    pub fn new(p: &ArmParams, seed: u64) -> Self {
        let q = &p.physics;
        Self {
            ideal: Joint::new(p),
            motor: p.theta_0,
            velocity: 0.0,
            shaft: p.theta_0,
            sensed: p.theta_0,
            stiffness: q.stiffness,
            inertia: q.inertia,
            jitter: q.jitter,
            backlash: q.backlash,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        }
    }

    /// Sends the increment `a` from the sensed angle and advances one tick; returns the new
    /// sensed angle.
    pub fn apply(&mut self, a: f64) -> f64 {
        let goal = self.ideal.command(self.sensed, a);
        // Lag and inertia: the motor is pulled toward the goal and keeps part of its velocity.
        self.velocity = self.inertia * self.velocity + self.stiffness * (goal - self.motor);
        self.motor += self.velocity;
        // Backlash: the shaft only moves once the motor has taken up the slack.
        let half = self.backlash / 2.0;
        if self.motor - self.shaft > half {
            self.shaft = self.motor - half;
        } else if self.shaft - self.motor > half {
            self.shaft = self.motor + half;
        }
        let noise = |rng: &mut Xoshiro256PlusPlus| -> f64 { StandardNormal.sample(rng) };
        let shake = self.jitter * noise(&mut self.rng);
        let (lo, hi) = self.ideal.limits();
        self.shaft = (self.shaft + shake).clamp(lo, hi);
        self.motor = self.motor.clamp(lo, hi);
        self.sensed = (self.shaft + self.jitter * noise(&mut self.rng)).clamp(lo, hi);
        self.sensed
    }

    /// The angle the sensor reads.
    pub fn theta(&self) -> f64 {
        self.sensed
    }
}

impl Joint {
    /// The joint range.
    pub fn limits(&self) -> (f64, f64) {
        (self.command(f64::NEG_INFINITY, 0.0), self.command(f64::INFINITY, 0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PhysicalParams;

    fn params(jitter: f64, backlash: f64) -> ArmParams {
        ArmParams {
            theta_min: 0.0349,
            theta_max: 1.5446,
            max_step: 0.05,
            theta_0: 0.5,
            physical: true,
            physics: PhysicalParams { stiffness: 0.5, inertia: 0.3, jitter, backlash },
            three_link: crate::ThreeLinkParams::default(),
        }
    }

    #[test]
    fn lags_behind_but_reaches_the_commanded_angle() {
        let mut ideal = Joint::new(&params(0.0, 0.0));
        let mut phys = PhysicalJoint::new(&params(0.0, 0.0), 1);
        let (i1, p1) = (ideal.apply(0.05), phys.apply(0.05));
        assert!(p1 < i1, "the motor lags: {p1} vs {i1}");
        for _ in 0..200 {
            phys.apply(0.0);
        }
        let settled = phys.theta();
        assert!((phys.apply(0.0) - settled).abs() < 1e-9, "settled once the command holds");
        assert!(settled > 0.5, "moved toward the commanded angle");
    }

    #[test]
    fn backlash_swallows_small_reversals() {
        let mut phys = PhysicalJoint::new(&params(0.0, 0.02), 1);
        for _ in 0..50 {
            phys.apply(0.01);
        }
        let up = phys.theta();
        phys.apply(-0.005);
        for _ in 0..20 {
            phys.apply(0.0);
        }
        assert!((phys.theta() - up).abs() < 0.011, "moved {}", phys.theta() - up);
    }

    #[test]
    fn jitter_is_seeded_and_stays_in_range() {
        let mut a = PhysicalJoint::new(&params(0.01, 0.0), 3);
        let mut b = PhysicalJoint::new(&params(0.01, 0.0), 3);
        for _ in 0..1000 {
            let (x, y) = (a.apply(0.05), b.apply(0.05));
            assert_eq!(x, y);
            assert!((0.0349..=1.5446).contains(&x));
        }
    }
}
