//! What one tick of a trial or a run produced, as the figures draw it (Figure 2, the report's
//! learning figure).

use acrl_arm::JointVec;

/// What one tick produced, for the figures: every joint's values, and the arm's reward.
#[derive(Debug, Clone, Copy)]
pub struct TickRecord {
    /// Each joint's angle.
    pub theta: JointVec,
    /// Each joint's target angle.
    pub target: JointVec,
    /// The whole arm's reward of the tick (the mean of the joints').
    pub reward: f64,
    /// Each joint's action selected at the tick (before the arm clips it).
    pub a: JointVec,
    /// Each joint's policy mean.
    pub mu: JointVec,
    /// Each joint's policy standard deviation.
    pub sigma: JointVec,
    /// Each joint's `H(s, a)` of its action, where the learner learns `H`.
    pub h: Option<JointVec>,
    /// How many joints the vectors hold.
    pub joints: usize,
}
