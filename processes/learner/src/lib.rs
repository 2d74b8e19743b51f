//! The continuous actor-critic of Algorithm 1 (Section 3.1), in small parts named as the paper
//! names them: eligibility [`traces`], the Gaussian [`policy`] (`mu`, `sigma`), the TD
//! [`critic`] (`v`, `e_v`), one [`actor`] per joint (`w_mu`, `w_sigma`, `e_mu`, `e_sigma`),
//! and the [`agent`] that runs lines 3-14 once per control tick; [`credit`], not in the paper,
//! optionally credits the human's presses over a history window rather than in the reward, and
//! [`model`] learns `H`, a model of them, and a potential over state and action. The weights and their
//! [`traces`] are stored so that a tick costs time in proportion to the 16 active features,
//! not to all 491.
//!
//! Pure: no IPC, no clock, no I/O; every random draw comes from the agent's own seeded stream,
//! so a run is reproducible to the bit.

pub mod actor;
pub mod agent;
pub mod arm;
pub mod credit;
pub mod critic;
pub mod model;
pub mod params;
pub mod policy;
pub mod traces;

pub use agent::{ActorCritic, UpdateOutcome};
pub use arm::{ArmLearner, ArmLearnerError, CriticReward};
pub use credit::{CreditWindow, CreditWindowError, HumanCredit, WindowBaseline};
pub use model::{HumanModel, ModelView};
pub use params::{CriticLayout, LearnerParams, LearnerParamsError};
pub use policy::JointAction;
