//! What can go wrong writing the experiment's outputs; every error names the file.

use crate::plots::PlotError;
use std::path::PathBuf;

/// An error of [`super::write`].
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The output folder or a file could not be created or written.
    #[error("{path}: {what}: {source}")]
    Io { path: PathBuf, what: &'static str, source: std::io::Error },
    /// The plotting library could not draw or write a figure (the error names it).
    #[error(transparent)]
    Plot(#[from] PlotError),
}
