//! `acrl`: continuous actor-critic learning from myoelectric control and human feedback
//! (Mathewson & Pilarski), as an in-process experiment runner and a multi-process pipeline.
//!
//! The learning and the world live in the pure cores under `processes/`, the in-process
//! experiment, the study and the figures in `acrl-analysis`; this crate holds the command
//! line, the benchmarks, the report of a run and the pipeline's process shells and supervisor.

pub mod bench;
pub mod cli;
pub mod dashboard;
pub use acrl_analysis::experiment;
pub use acrl_devices as devices;
pub mod logging;
pub mod pipeline;
pub use acrl_analysis::plots;
pub use acrl_record as record;
pub mod reference;
pub mod report;
pub use acrl_analysis::study;
