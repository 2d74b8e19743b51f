//! What can go wrong drawing a run folder's figures. Every error names the file (or folder) at
//! fault.

use super::hgrm::HgrmError;
use crate::pipeline::results::ResultsError;
use crate::plots::PlotError;
use crate::record::RecordError;
use acrl_shared::config::ConfigError;
use std::path::PathBuf;

/// An error of `acrl report` (and of the figures `acrl bench` draws the same way).
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The folder asked for does not exist.
    #[error("{0}: no such run folder")]
    NoFolder(PathBuf),
    /// The folder holds neither histograms nor a recording, so there is nothing to draw.
    #[error("{0}: nothing to report: no latency/*.hgrm and no recording.mcap (is it a run folder?)")]
    Nothing(PathBuf),
    /// A file or folder that could not be read, listed or created.
    #[error("{path}: {what}: {source}")]
    Io { path: PathBuf, what: &'static str, source: std::io::Error },
    /// The run's `config.toml` (the error names it).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The run's `summary.json`.
    #[error(transparent)]
    Summary(#[from] ResultsError),
    /// A latency histogram (`latency/*.hgrm`) that could not be read.
    #[error(transparent)]
    Histogram(#[from] HgrmError),
    /// The run's recording that could not be read.
    #[error(transparent)]
    Recording(#[from] RecordError),
    /// A recorded topic without a field the figures need.
    #[error("{path}: /{topic} has no {kind} field `{field}`")]
    Field { path: PathBuf, topic: String, field: &'static str, kind: &'static str },
    /// The plotting library could not draw or write a figure (the error names it).
    #[error(transparent)]
    Plot(#[from] PlotError),
}
