//! The joint a run drives: the ideal simulated joint, or the physical one, as configured.

use crate::{ArmParams, Joint, PhysicalJoint};

/// The configured joint model.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum ArmModel {
    /// Goes exactly where it is sent.
    Ideal(Joint),
    /// Lags, jitters and has backlash.
    Physical(PhysicalJoint),
}

impl ArmModel {
    /// The joint of `params` (physical if `params.physical`), its noise from `seed`.
    pub fn new(params: &ArmParams, seed: u64) -> Self {
        if params.physical {
            Self::Physical(PhysicalJoint::new(params, seed))
        } else {
            Self::Ideal(Joint::new(params))
        }
    }

    /// The sensed angle.
    pub fn theta(&self) -> f64 {
        match self {
            Self::Ideal(j) => j.theta(),
            Self::Physical(j) => j.theta(),
        }
    }

    /// Applies the increment `a` (clipped to the step and the range) and returns the new angle.
    pub fn apply(&mut self, a: f64) -> f64 {
        match self {
            Self::Ideal(j) => j.apply(a),
            Self::Physical(j) => j.apply(a),
        }
    }
}
