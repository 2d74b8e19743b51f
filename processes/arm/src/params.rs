//! Parameters of the joint (Section 4), of its optional physical imperfections and of the
//! target trajectory (ours: the paper gives only "two-phase, periodic, well within the range").

use serde::{Deserialize, Serialize};

/// The joint and how actions move it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmParams {
    /// Lower joint limit, rad (Nao left elbow roll: 0.0349).
    pub theta_min: f64,
    /// Upper joint limit, rad (Nao left elbow roll: 1.5446).
    pub theta_max: f64,
    /// Actions are clipped to `[-max_step, max_step]` rad per tick (paper: 0.05).
    pub max_step: f64,
    /// The joint angle at tick 0.
    pub theta_0: f64,
    /// Simulate what the paper blames for the simulation-to-robot gap.
    pub physical: bool,
    /// Motor lag, inertia, jitter and backlash, used when `physical` is set.
    pub physics: PhysicalParams,
    /// The three-link arm with dynamics (`devices.arm = "sim:three_link"`).
    #[serde(default)]
    pub three_link: ThreeLinkParams,
}

/// A planar arm of three uniform links (shoulder, elbow, wrist) driven by joint torques, after
/// the three-link arm simulation of Pilarski et al.'s two-joint experiment (ICRA 2011): each
/// tick's increment is the goal of a position servo per joint, whose torque, limited, moves
/// the links through their dynamics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThreeLinkParams {
    /// Link masses, kg, shoulder to wrist (ICRA 2011: 1.8, 1.1, 0.4).
    pub masses: [f64; 3],
    /// Link lengths, m (ICRA 2011: 1 each).
    pub lengths: [f64; 3],
    /// The largest torque each joint's motor gives, N m.
    pub max_torque: [f64; 3],
    /// Each servo's proportional gain, N m per rad.
    pub kp: [f64; 3],
    /// Each servo's derivative gain, N m s per rad.
    pub kd: [f64; 3],
    /// Viscous friction of each joint, N m s per rad.
    pub damping: [f64; 3],
    /// Gravity along the plane's downward axis, m/s^2 (0: the arm moves in a horizontal plane).
    pub gravity: f64,
    /// Integration steps per control tick.
    pub substeps: u32,
}

impl Default for ThreeLinkParams {
    fn default() -> Self {
        Self {
            masses: [1.8, 1.1, 0.4],
            lengths: [1.0, 1.0, 1.0],
            max_torque: [150.0, 80.0, 20.0],
            kp: [4000.0, 1500.0, 200.0],
            kd: [120.0, 45.0, 6.0],
            damping: [0.5, 0.3, 0.1],
            gravity: 0.0,
            substeps: 20,
        }
    }
}

/// The physical joint's imperfections (Section 6: "heat, inertia, and/or mechanical jitter").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicalParams {
    /// Fraction of the remaining distance to the commanded angle closed per tick (motor lag).
    pub stiffness: f64,
    /// Fraction of the last tick's velocity kept (inertia).
    pub inertia: f64,
    /// Standard deviation of the angle sensor noise and of the shaft's jitter, rad.
    pub jitter: f64,
    /// Dead band of the gear train, rad: the output follows the motor only past it.
    pub backlash: f64,
}

/// The demonstrated target: a low (retracted) and a high (reached) level, alternating.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryParams {
    /// The retracted angle, rad.
    pub low: f64,
    /// The reached angle, rad.
    pub high: f64,
    /// One full reach-and-retract cycle, seconds.
    pub period_s: f64,
    /// Duration of each move between the levels (a half-cosine), seconds.
    pub transition_s: f64,
    /// How much later than the run's clock this trajectory runs, seconds: joints of one arm
    /// move one after another rather than all at once (0 for the paper's one joint). (Always
    /// written: the role states' binary encoding has no optional fields.)
    #[serde(default)]
    pub phase_s: f64,
}

/// A parameter at fault: its key below `arm` or `target` and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmParamsError {
    /// The key, e.g. `theta_max`.
    pub key: &'static str,
    /// What is wrong with its value.
    pub problem: String,
}

impl std::fmt::Display for ArmParamsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.key, self.problem)
    }
}

impl std::error::Error for ArmParamsError {}

fn check(ok: bool, key: &'static str, problem: impl FnOnce() -> String) -> Result<(), ArmParamsError> {
    if ok { Ok(()) } else { Err(ArmParamsError { key, problem: problem() }) }
}

impl ArmParams {
    /// Refuses reversed limits, a start outside them and non-positive steps.
    pub fn validate(&self) -> Result<(), ArmParamsError> {
        let (lo, hi) = (self.theta_min, self.theta_max);
        check(lo.is_finite() && hi.is_finite() && lo < hi, "theta_max", || {
            format!("limits [{lo}, {hi}] are reversed or empty")
        })?;
        check(self.max_step.is_finite() && self.max_step > 0.0, "max_step", || {
            format!("{} must be > 0", self.max_step)
        })?;
        check((lo..=hi).contains(&self.theta_0), "theta_0", || {
            format!("{} is outside the joint limits [{lo}, {hi}]", self.theta_0)
        })?;
        let p = &self.physics;
        check(p.stiffness > 0.0 && p.stiffness <= 1.0, "physics.stiffness", || {
            format!("{} must be in (0, 1]", p.stiffness)
        })?;
        check((0.0..1.0).contains(&p.inertia), "physics.inertia", || {
            format!("{} must be in [0, 1)", p.inertia)
        })?;
        check(p.jitter.is_finite() && p.jitter >= 0.0, "physics.jitter", || {
            format!("{} must be >= 0", p.jitter)
        })?;
        check(p.backlash.is_finite() && p.backlash >= 0.0, "physics.backlash", || {
            format!("{} must be >= 0", p.backlash)
        })?;
        self.three_link.validate()
    }
}

impl ThreeLinkParams {
    /// Refuses non-positive masses, lengths, torques and gains, negative damping and no steps.
    pub fn validate(&self) -> Result<(), ArmParamsError> {
        let positive: [(&'static str, &[f64; 3]); 4] = [
            ("three_link.masses", &self.masses),
            ("three_link.lengths", &self.lengths),
            ("three_link.max_torque", &self.max_torque),
            ("three_link.kp", &self.kp),
        ];
        for (key, values) in positive {
            for &v in values {
                check(v.is_finite() && v > 0.0, key, || format!("{v} must be > 0"))?;
            }
        }
        for (key, values) in [("three_link.kd", &self.kd), ("three_link.damping", &self.damping)] {
            for &v in values {
                check(v.is_finite() && v >= 0.0, key, || format!("{v} must be >= 0"))?;
            }
        }
        check(self.gravity.is_finite() && self.gravity >= 0.0, "three_link.gravity", || {
            format!("{} must be >= 0", self.gravity)
        })?;
        check(self.substeps >= 1, "three_link.substeps", || "at least 1 step a tick is needed".into())
    }
}

impl TrajectoryParams {
    /// Refuses levels outside the joint's range, reversed levels and impossible timing.
    pub fn validate(&self, arm: &ArmParams) -> Result<(), ArmParamsError> {
        let range = arm.theta_min..=arm.theta_max;
        check(range.contains(&self.low), "low", || {
            format!("{} is outside the joint limits [{}, {}]", self.low, arm.theta_min, arm.theta_max)
        })?;
        check(range.contains(&self.high), "high", || {
            format!("{} is outside the joint limits [{}, {}]", self.high, arm.theta_min, arm.theta_max)
        })?;
        check(self.low < self.high, "high", || format!("{} must be above low = {}", self.high, self.low))?;
        check(self.period_s.is_finite() && self.period_s > 0.0, "period_s", || {
            format!("{} must be > 0", self.period_s)
        })?;
        check(self.transition_s >= 0.0 && self.transition_s <= self.period_s / 2.0, "transition_s", || {
            format!("{} must be in [0, period_s / 2]", self.transition_s)
        })?;
        check(self.phase_s.is_finite(), "phase_s", || format!("{} must be finite", self.phase_s))
    }
}
