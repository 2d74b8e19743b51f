//! The floors of the task, run on the same world as the learner: an arm that never moves, the
//! learner's initial policy acting unlearned throughout (what acting without learning scores:
//! the still arm flatters, since `theta_0` is the low target level and an arm that stays there
//! is on target half the time), and an oracle that follows the target within the arm's
//! 0.05 rad clip, as late as the person's EMG follows it (what a perfect policy of this state
//! could score).

use crate::experiment::trial::Trial;
use acrl_arm::JointVec;
use acrl_shared::Config;
use acrl_shared::world::{self, tick_time};

/// Which floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Floor {
    /// The joint stays at `arm.theta_0`.
    StillArm,
    /// The learner's initial policy (`mu = 0`, `sigma = 1`, all weights 0) acts, never updated.
    Unlearned,
    /// Each tick the joint is sent to where the target was `emg.sim.delay_s` before the next tick.
    Oracle,
}

impl Floor {
    /// Every floor, in table order.
    pub const ALL: [Self; 3] = [Self::StillArm, Self::Unlearned, Self::Oracle];

    /// The name in tables, CSV and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::StillArm => "still-arm",
            Self::Unlearned => "unlearned",
            Self::Oracle => "oracle",
        }
    }
}

/// Runs `steps` ticks of `floor` on the world of `seed` (the arm's noise, if it is physical;
/// the learner's stream of actions for the unlearned policy); calls `each_tick(k, errors)`
/// with each joint's `|theta - target|`.
pub fn run_floor(cfg: &Config, floor: Floor, seed: u64, steps: u64, mut each_tick: impl FnMut(u64, &[f64])) {
    let n = cfg.joint_count();
    if floor == Floor::Unlearned {
        let mut trial = Trial::unlearned(cfg, seed, steps);
        for k in 0..steps {
            let t = trial.step();
            each_tick(k, (t.theta - t.target).abs().rows(0, n).as_slice());
        }
        return;
    }
    let rate = cfg.run.rate_hz;
    let targets = world::targets(cfg);
    let mut arm = world::sim_arm(cfg, seed);
    for k in 0..steps {
        let theta = arm.theta();
        each_tick(k, (theta - targets.at(tick_time(k, rate))).abs().rows(0, n).as_slice());
        let a = match floor {
            Floor::Oracle => targets.at(tick_time(k + 1, rate) - cfg.emg.sim.delay_s) - theta,
            Floor::StillArm | Floor::Unlearned => JointVec::zeros(),
        };
        arm.apply(&a);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mae(floor: Floor) -> f64 {
        let cfg = Config::paper();
        let mut sum = 0.0;
        run_floor(&cfg, floor, 1, 40_000, |_, e| sum += e[0]);
        sum / 40_000.0
    }

    #[test]
    fn the_oracle_is_far_below_the_still_arm_and_the_unlearned_policy_above_it() {
        let (still, oracle) = (mae(Floor::StillArm), mae(Floor::Oracle));
        // The initial policy's actions, sigma = 1 clipped to 0.05 rad, walk the joint at random
        // between its limits.
        let unlearned = mae(Floor::Unlearned);
        assert!(unlearned > still + 0.05, "unlearned {unlearned}, still arm {still}");
        // Theta_0 = 0.5 rad is the retracted level: the still arm is off by the reach (0.6 rad)
        // for a little under half of each period.
        assert!((0.2..0.35).contains(&still), "still arm {still}");
        // The oracle lags by 0.1 s on moves of 0.6 rad in 1 s, and is exact on the holds.
        assert!(oracle < 0.05 && oracle > 0.0, "oracle {oracle}");
    }
}
