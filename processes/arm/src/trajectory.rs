//! The target the learner's joint must follow: the two-phase periodic trajectory demonstrated
//! with the robot's other arm (Section 4), and the person's intent that drives the EMG; with
//! several joints, one trajectory per joint ([`Targets`]).

use crate::{JointVec, TrajectoryParams};
use serde::{Deserialize, Serialize};

/// Each period is a reach (a half-cosine move from low to high, then holding high) followed by a
/// retract (the move back down, then holding low); the trajectory starts at the low level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    p: TrajectoryParams,
}

impl Trajectory {
    /// The trajectory of the given parameters.
    pub fn new(p: &TrajectoryParams) -> Self {
        Self { p: p.clone() }
    }

    /// How far into the reach the demonstration is at time `t` seconds: 0 retracted, 1 reached.
    /// Negative times are retracted.
    pub fn reach(&self, t: f64) -> f64 {
        self.reach_held_until(t).0
    }

    /// [`Trajectory::reach`] at `t` and, where the demonstration holds a level (before it
    /// starts, or with a move done), a time `until` such that every time in `[t, until)` has the
    /// same reach to the bit: the EMG's intent, computed at every sample, then need not be
    /// computed again until the hold ends.
    #[inline]
    pub fn reach_held_until(&self, t: f64) -> (f64, Option<f64>) {
        // The trajectory's own time; `until` is given back on the caller's clock.
        let phase = self.p.phase_s;
        let (reach, until) = self.reach_held_until_own(t - phase);
        (reach, until.map(|u| u + phase))
    }

    /// [`Trajectory::reach_held_until`] on the trajectory's own clock (its phase taken off).
    #[inline]
    fn reach_held_until_own(&self, t: f64) -> (f64, Option<f64>) {
        if t <= 0.0 {
            return (0.0, Some(0.0));
        }
        let half = self.p.period_s / 2.0;
        // `t > 0`, so truncation is the floor; a cast, where `floor` is a library call on
        // baseline x86-64, and this runs for every EMG sample. Signed, as baseline x86-64
        // converts only signed integers in one instruction (the same floor below 2^63 periods).
        let periods = (t / self.p.period_s) as i64 as f64;
        let start = periods * self.p.period_s;
        let phase = t - start;
        let (from, since, end) = if phase < half {
            (0.0, phase, start + half)
        } else {
            (1.0, phase - half, start + self.p.period_s)
        };
        // `from` is where this half's move starts: low (0) for the reach, high (1) for the retract.
        let to = 1.0 - from;
        if since >= self.p.transition_s || self.p.transition_s == 0.0 {
            // Each step above is monotone in `t`, so a later time of the same half period takes
            // the same branches; stopping 1/1024 of a period short of the half's end, far more
            // than the few ulps of rounding in `phase` below 2^30 periods, keeps it in that half.
            let until = (periods < 1_073_741_824.0).then(|| end - self.p.period_s / 1024.0);
            return (to, until);
        }
        let x = since / self.p.transition_s;
        let s = 0.5 - 0.5 * (std::f64::consts::PI * x).cos();
        (from + (to - from) * s, None)
    }

    /// The target angle at time `t` seconds.
    pub fn target(&self, t: f64) -> f64 {
        self.p.low + (self.p.high - self.p.low) * self.reach(t)
    }
}

/// The targets of every joint of an arm, each its own trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Targets {
    joints: Vec<Trajectory>,
}

impl Targets {
    /// One trajectory per joint, in joint order (at most [`crate::MAX_JOINTS`]).
    pub fn new(joints: &[TrajectoryParams]) -> Self {
        assert!(joints.len() <= crate::MAX_JOINTS, "{} joints exceed the limit", joints.len());
        Self { joints: joints.iter().map(Trajectory::new).collect() }
    }

    /// Every joint's target angle at time `t` seconds.
    pub fn at(&self, t: f64) -> JointVec {
        let mut out = JointVec::zeros();
        for (o, traj) in out.iter_mut().zip(&self.joints) {
            *o = traj.target(t);
        }
        out
    }

    /// The trajectory of each joint.
    pub fn joints(&self) -> &[Trajectory] {
        &self.joints
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traj() -> Trajectory {
        Trajectory::new(&TrajectoryParams {
            low: 0.4,
            high: 1.2,
            period_s: 8.0,
            transition_s: 1.0,
            phase_s: 0.0,
        })
    }

    #[test]
    fn a_phase_delays_the_trajectory_and_its_holds() {
        let p = TrajectoryParams { low: 0.4, high: 1.2, period_s: 8.0, transition_s: 1.0, phase_s: 0.0 };
        let late = Trajectory::new(&TrajectoryParams { phase_s: 2.5, ..p.clone() });
        let now = Trajectory::new(&p);
        for i in 0..2000 {
            let t = i as f64 * 0.0137;
            // Late by the phase, to rounding (`(t + 2.5) - 2.5` need not be `t`).
            assert!((late.target(t + 2.5) - now.target(t)).abs() < 1e-12, "{t}");
            let (until, until0) = (late.reach_held_until(t + 2.5).1, now.reach_held_until(t).1);
            assert_eq!(until.is_some(), until0.is_some(), "{t}");
            assert!(until.zip(until0).is_none_or(|(u, u0)| (u - 2.5 - u0).abs() < 1e-9), "{t}");
        }
        let targets = Targets::new(&[p.clone(), TrajectoryParams { phase_s: 2.5, ..p }]);
        let at = targets.at(3.0);
        assert_eq!((at[0], at[1]), (now.target(3.0), now.target(0.5)));
        assert!(at.iter().skip(2).all(|&v| v == 0.0), "lanes past the joints are 0");
    }

    #[test]
    fn alternates_between_the_two_levels() {
        let t = traj();
        assert_eq!(t.target(-1.0), 0.4);
        assert_eq!(t.target(0.0), 0.4);
        assert_eq!(t.target(1.5), 1.2, "after the reach it holds high");
        assert_eq!(t.target(5.5), 0.4, "after the retract it holds low");
        assert_eq!(t.target(9.5), 1.2);
        assert_eq!(t.target(13.5), 0.4);
        for mid in [t.target(0.5), t.target(4.5)] {
            assert!((mid - 0.8).abs() < 1e-12, "half-way through a move: {mid}");
        }
    }

    #[test]
    fn moves_are_smooth_and_monotone() {
        let t = traj();
        let mut prev = t.target(0.0);
        for i in 1..=100 {
            let v = t.target(i as f64 / 100.0);
            assert!(v >= prev);
            assert!(v - prev < 0.02);
            prev = v;
        }
    }

    #[test]
    fn a_hold_keeps_its_level_to_the_bit_until_it_ends() {
        let t = traj();
        let mut holds = 0;
        for i in 0..4000 {
            let at = i as f64 * 0.0123 - 3.0;
            let (reach, until) = t.reach_held_until(at);
            assert_eq!(reach.to_bits(), t.reach(at).to_bits());
            let Some(until) = until else { continue };
            holds += 1;
            assert!(until - at <= 4.0, "a hold ends with its half period: {at} .. {until}");
            for k in 0..=1000 {
                let later = at + (until - at) * k as f64 / 1000.0;
                if later < until {
                    assert_eq!(t.reach(later).to_bits(), reach.to_bits(), "{at} .. {later} .. {until}");
                }
            }
            let last = f64::from_bits(until.to_bits() - 1);
            assert_eq!(t.reach(last.max(at)), reach, "just before {until}");
        }
        assert!(holds > 2000, "most times are in a hold: {holds}");
    }

    #[test]
    fn levels_outside_the_joint_are_refused() {
        let arm = crate::ArmParams {
            theta_min: 0.0349,
            theta_max: 1.5446,
            max_step: 0.05,
            theta_0: 0.5,
            physical: false,
            physics: crate::PhysicalParams { stiffness: 1.0, inertia: 0.0, jitter: 0.0, backlash: 0.0 },
            three_link: crate::ThreeLinkParams::default(),
        };
        let mut p = TrajectoryParams { low: 0.4, high: 1.2, period_s: 8.0, transition_s: 1.0, phase_s: 0.0 };
        assert!(p.validate(&arm).is_ok());
        p.high = 2.0;
        assert_eq!(p.validate(&arm).unwrap_err().key, "high");
        p.high = 0.3;
        assert_eq!(p.validate(&arm).unwrap_err().key, "high");
        p.high = 1.2;
        p.transition_s = 5.0;
        assert_eq!(p.validate(&arm).unwrap_err().key, "transition_s");
    }
}
