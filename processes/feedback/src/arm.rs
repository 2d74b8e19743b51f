//! The simulated person of an arm of several joints: one [`Teacher`] watching the first joint
//! whose presses reward every joint ([`Scope::Arm`]), or one teacher per joint, each watching
//! and rewarding its own ([`Scope::Joint`]). The paper has one joint and one person; which of
//! the two a person of several joints is like is ours to choose, so both are offered. One
//! joint: the one teacher, to the bit.

use crate::params::Scope;
use crate::{FeedbackParams, Press, Sight, Teacher};
use serde::{Deserialize, Serialize};

/// The teacher, or the teachers, of an arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmTeacher {
    /// One teacher, or one per joint.
    teachers: Vec<Teacher>,
}

/// A press and the joint it rewards (`None`: every joint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPress {
    pub press: Press,
    pub joint: Option<usize>,
}

impl ArmTeacher {
    /// The teachers of `p.scope` for joints whose largest increments are `max_steps`; teacher
    /// `j` decides from the stream seeded by `seeds[j]` (the one teacher of the arm by
    /// `seeds[0]`).
    pub fn new(p: &FeedbackParams, control_rate_hz: f64, max_steps: &[f64], seeds: &[u64]) -> Self {
        let n = if p.scope == Scope::Joint { max_steps.len().max(1) } else { 1 };
        Self { teachers: (0..n).map(|j| Teacher::new(p, control_rate_hz, max_steps[j], seeds[j])).collect() }
    }

    /// Whether each joint has a teacher of its own.
    pub fn per_joint(&self) -> bool {
        self.teachers.len() > 1
    }

    /// The teachers see tick `sights[0].tick`: `sights[j]` is joint `j`'s view (the arm's one
    /// teacher sees the first joint's).
    pub fn observe(&mut self, sights: &[Sight]) {
        for (t, s) in self.teachers.iter_mut().zip(sights) {
            t.observe(s);
        }
    }

    /// Removes and returns the earliest-decided press due at or before `tick`, the first
    /// joint's teacher's first, with the joint it rewards.
    pub fn next_due(&mut self, tick: u64) -> Option<JointPress> {
        let per_joint = self.per_joint();
        self.teachers.iter_mut().enumerate().find_map(|(j, t)| {
            t.next_due(tick).map(|press| JointPress { press, joint: per_joint.then_some(j) })
        })
    }

    /// Removes and yields the presses due at or before `tick`, in [`ArmTeacher::next_due`]'s
    /// order.
    pub fn take_due(&mut self, tick: u64) -> impl Iterator<Item = JointPress> + '_ {
        std::iter::from_fn(move || self.next_due(tick))
    }

    /// The fewest ticks between seeing a tick and a press due from it (see [`Teacher::lead`]).
    pub fn lead(&self) -> u64 {
        self.teachers.iter().map(Teacher::lead).min().unwrap_or(1)
    }

    /// Presses lost because too many were waiting at once, over the teachers.
    pub fn dropped(&self) -> u64 {
        self.teachers.iter().map(Teacher::dropped).sum()
    }

    /// Judgements not made because `H` was sure, over the teachers.
    pub fn spared(&self) -> u64 {
        self.teachers.iter().map(Teacher::spared).sum()
    }

    /// Whether the (first) teacher is paying attention now.
    pub fn attentive(&self) -> bool {
        self.teachers[0].attentive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(scope: Scope) -> FeedbackParams {
        FeedbackParams { scope, ..crate::teacher::tests::params() }
    }

    /// Two joints, the first always on target, the second always far off it.
    fn sights(k: u64) -> [Sight; 2] {
        [
            Sight { tick: k, theta: 0.5, target: 0.5, action: None },
            Sight { tick: k, theta: 1.0, target: 0.2, action: None },
        ]
    }

    fn presses(scope: Scope) -> Vec<JointPress> {
        let mut t = ArmTeacher::new(&params(scope), 33.0, &[0.05, 0.05], &[7, 8]);
        let mut out = Vec::new();
        for k in 0..3000 {
            t.observe(&sights(k));
            out.extend(t.take_due(k));
        }
        out
    }

    #[test]
    fn per_joint_teachers_judge_their_own_joint_and_the_arms_teacher_the_first() {
        let arm = presses(Scope::Arm);
        assert!(arm.len() > 100 && arm.iter().all(|p| p.joint.is_none()), "every press to every joint");
        // The first joint is on target: good.
        let good = arm.iter().filter(|p| p.press.value > 0.0).count();
        assert!(good as f64 > 0.9 * arm.len() as f64, "{good} of {}", arm.len());
        let joint = presses(Scope::Joint);
        let of = |j| joint.iter().filter(move |p| p.joint == Some(j));
        assert!(of(0).count() > 100 && of(1).count() > 100);
        assert!(of(0).filter(|p| p.press.value > 0.0).count() as f64 > 0.9 * of(0).count() as f64);
        assert!(of(1).filter(|p| p.press.value < 0.0).count() as f64 > 0.9 * of(1).count() as f64);
    }

    #[test]
    fn one_joint_is_the_one_teacher_in_either_scope() {
        let one = Teacher::new(&params(Scope::Arm), 33.0, 0.05, 7);
        for scope in [Scope::Arm, Scope::Joint] {
            let mut arm = ArmTeacher::new(&params(scope), 33.0, &[0.05], &[7]);
            let mut single = one.clone();
            for k in 0..2000 {
                let s = Sight { tick: k, theta: 0.3 + 0.001 * k as f64, target: 0.6, action: None };
                arm.observe(&[s]);
                single.observe(&s);
                let a: Vec<Press> = arm.take_due(k).map(|p| p.press).collect();
                let b: Vec<Press> = single.take_due(k).collect();
                assert_eq!(a, b, "tick {k}");
            }
        }
    }
}
