//! `acrl-analysis`: the paper's experiments in one process, and what is read from them.
//!
//! The [`experiment`] runs trials of the pure cores under `processes/` side by side (no
//! processes, no IPC, no clock): the reference every lockstep pipeline run is compared with,
//! to the bit. The [`study`] designs and tests the claims over independent seed blocks, and
//! [`plots`] draws the paper's figures and the study's. The benchmarks and the report of a
//! run, which read a pipeline's own files, stay with the `acrl` command.

pub mod experiment;
pub mod plots;
pub mod study;
