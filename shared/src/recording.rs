//! How a run is recorded and shown live: the MCAP file's chunk compression and the address of
//! the Foxglove WebSocket server that serves the same channels while the run goes on.

use serde::{Deserialize, Serialize};
use std::net::SocketAddr;

/// The `[record]` section.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordParams {
    /// How the recording's chunks are compressed.
    pub compression: Compression,
    /// Where the live view listens (`acrl run --live`); none: no live view.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub live: Option<SocketAddr>,
}

impl Default for RecordParams {
    fn default() -> Self {
        Self { compression: Compression::None, live: None }
    }
}

/// The chunk compression of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compression {
    /// Chunks as written: the cheapest for the recorder.
    None,
    /// Zstandard: about half the size (the samples are mostly floating-point noise).
    Zstd,
}

/// The address `acrl run --live` listens on without one: Foxglove's default connection.
pub const DEFAULT_LIVE_ADDR: &str = "127.0.0.1:8765";
