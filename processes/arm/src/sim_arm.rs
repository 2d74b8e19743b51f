//! The simulated arm a run drives: its joints side by side, each the paper's kinematic joint
//! (ideal or physical), or the three-link arm with dynamics, whose joints move together.

use crate::{ArmModel, ArmParams, JointVec, ThreeLinkArm};
use serde::{Deserialize, Serialize};

/// Which simulated arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SimKind {
    /// Each joint on its own, as the paper's simulated elbow.
    Joints,
    /// The three-link arm (shoulder, elbow, wrist) with dynamics.
    ThreeLink,
}

/// The simulated arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SimArm {
    /// Independent joints, in joint order.
    Joints(Vec<ArmModel>),
    /// The three-link arm.
    ThreeLink(Box<ThreeLinkArm>),
}

/// A simulated arm that cannot be built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SimArmError(pub String);

impl std::fmt::Display for SimArmError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SimArmError {}

impl SimArm {
    /// The arm of `kind` over `joints` (each joint's limits, start and step), ticking every
    /// `tick_s` seconds; `seeds` gives each physical joint its noise, one per joint.
    pub fn new(kind: SimKind, joints: &[ArmParams], seeds: &[u64], tick_s: f64) -> Result<Self, SimArmError> {
        match kind {
            SimKind::Joints => {
                Ok(Self::Joints(joints.iter().zip(seeds).map(|(p, &seed)| ArmModel::new(p, seed)).collect()))
            }
            SimKind::ThreeLink => {
                let three: &[ArmParams; 3] = joints.try_into().map_err(|_| {
                    SimArmError(format!(
                        "the three-link arm has 3 joints (shoulder, elbow, wrist); {} are configured",
                        joints.len()
                    ))
                })?;
                Ok(Self::ThreeLink(Box::new(ThreeLinkArm::new(&three[0].three_link, three, tick_s))))
            }
        }
    }

    /// The sensed angle of every joint.
    pub fn theta(&self) -> JointVec {
        match self {
            Self::Joints(joints) => {
                let mut out = JointVec::zeros();
                for (o, j) in out.iter_mut().zip(joints) {
                    *o = j.theta();
                }
                out
            }
            Self::ThreeLink(arm) => arm.theta(),
        }
    }

    /// Applies each joint's increment (clipped to its step and range) and returns the new angles.
    pub fn apply(&mut self, a: &JointVec) -> JointVec {
        match self {
            Self::Joints(joints) => {
                for (j, &a) in joints.iter_mut().zip(a.iter()) {
                    j.apply(a);
                }
                self.theta()
            }
            Self::ThreeLink(arm) => arm.apply(a),
        }
    }

    /// How many joints the arm has.
    pub fn joints(&self) -> usize {
        match self {
            Self::Joints(joints) => joints.len(),
            Self::ThreeLink(_) => 3,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{PhysicalParams, ThreeLinkParams};

    fn joint(lo: f64, hi: f64, theta_0: f64) -> ArmParams {
        ArmParams {
            theta_min: lo,
            theta_max: hi,
            max_step: 0.05,
            theta_0,
            physical: false,
            physics: PhysicalParams { stiffness: 0.5, inertia: 0.3, jitter: 0.0, backlash: 0.0 },
            three_link: ThreeLinkParams::default(),
        }
    }

    #[test]
    fn one_joint_moves_as_the_paper_joint_to_the_bit() {
        let p = joint(0.0349, 1.5446, 0.5);
        let mut arm = SimArm::new(SimKind::Joints, std::slice::from_ref(&p), &[7], 0.03).unwrap();
        let mut alone = ArmModel::new(&p, 7);
        for k in 0..500 {
            let a = ((k * 37) % 11) as f64 / 100.0 - 0.05;
            let mut v = JointVec::zeros();
            v[0] = a;
            assert_eq!(arm.apply(&v)[0].to_bits(), alone.apply(a).to_bits());
        }
    }

    #[test]
    fn joints_side_by_side_move_independently() {
        let joints = [joint(0.0, 1.0, 0.5), joint(-1.0, 0.0, -0.5)];
        let mut arm = SimArm::new(SimKind::Joints, &joints, &[1, 2], 0.03).unwrap();
        let mut a = JointVec::zeros();
        (a[0], a[1]) = (0.04, -0.2);
        let theta = arm.apply(&a);
        assert!((theta[0] - 0.54).abs() < 1e-12 && (theta[1] + 0.55).abs() < 1e-12, "{theta}");
        assert_eq!(arm.joints(), 2);
    }

    #[test]
    fn the_three_link_arm_needs_three_joints() {
        let e = SimArm::new(SimKind::ThreeLink, &[joint(0.0, 1.0, 0.5)], &[1], 0.03).unwrap_err();
        assert!(e.0.contains("3 joints") && e.0.contains("1 are configured"), "{e}");
    }
}
