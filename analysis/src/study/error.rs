//! What a study refuses before it runs anything: a sweep, a condition or a plan it cannot run.
//! Every error names the argument, key, condition or sweep point at fault.

use super::sweep::Point;
use super::{BLOCK_STRIDE, CALIBRATION_BLOCK, Condition, design};
use acrl_shared::config::ConfigError;

/// Why a study's sweep, conditions or plan cannot be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StudyError {
    /// A `--sweep` that is not of the form `KEY=V1,V2,...`.
    #[error("--sweep '{arg}': expected KEY=V1,V2,... (for instance reward.human_decay=0.01,0.99)")]
    SweepForm { arg: String },
    /// A `--sweep` whose key or one of whose values is empty.
    #[error("--sweep '{arg}': a key and values separated by commas, none empty")]
    SweepEmpty { arg: String },
    /// Two `--sweep`s of the same key, whose points would clash.
    #[error("--sweep names {key} twice")]
    SweptTwice { key: String },
    /// A condition name that no condition has.
    #[error(
        "unknown condition '{name}' (expected one of: {})",
        design::ALL.iter().map(|v| v.name).collect::<Vec<_>>().join(", ")
    )]
    UnknownCondition { name: String },
    /// A plan with no trial, no block or no step, which would run nothing.
    #[error("--trials, --blocks and --steps must each be at least 1")]
    NothingToRun,
    /// More trials per block than the seeds between two blocks' first trials.
    #[error("--trials {trials} is more than {}: blocks would share seeds", BLOCK_STRIDE)]
    TooManyTrials { trials: u64 },
    /// So many blocks that the last would be the calibration block.
    #[error(
        "--blocks {blocks} is more than {}: block {} calibrates the matched controls",
        CALIBRATION_BLOCK,
        CALIBRATION_BLOCK
    )]
    TooManyBlocks { blocks: u64 },
    /// `--conditions` given, but naming none.
    #[error("--conditions names no condition")]
    NoCondition,
    /// A condition's overrides that the configuration does not take.
    #[error("condition {condition}: {source}")]
    Condition { condition: Condition, source: ConfigError },
    /// A condition that cannot be configured at one point of the sweep.
    #[error("sweep point {}: {source}", point.label())]
    Point { point: Point, source: Box<StudyError> },
}
