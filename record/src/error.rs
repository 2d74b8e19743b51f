//! What can go wrong writing or reading a recording. Every error names the file; those about
//! one topic name it too.

use acrl_shared::storage::{self, NoSpace};
use std::path::{Path, PathBuf};

/// An error of [`super::Recording`] or of reading a recording back.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created, read, written or synced.
    #[error("{path}: {what}: {source}")]
    Io { path: PathBuf, what: &'static str, source: std::io::Error },
    /// The `mcap` library refused a record (`what`: which).
    #[error("{path}: {what}: {source}")]
    Mcap { path: PathBuf, what: String, source: mcap::McapError },
    /// A topic name that cannot be registered, or one registered with another payload type.
    #[error("{path}: cannot add topic `{topic}`: {why}")]
    Topic { path: PathBuf, topic: String, why: String },
    /// A topic that the recording's mirror (the live view) refused to offer.
    #[error("{path}: cannot add topic `{topic}`: {source}")]
    Mirror { path: PathBuf, topic: String, source: super::MirrorError },
    /// A [`super::TopicId`] of another recording.
    #[error("{path}: unknown topic id {id}")]
    UnknownTopic { path: PathBuf, id: usize },
    /// A sample of another payload type than its topic's.
    #[error("{path}: cannot write to /{topic}: a {sample} sample on a topic of {held}")]
    WrongType { path: PathBuf, topic: String, sample: &'static str, held: &'static str },
    /// A gap that ends before it starts.
    #[error("{path}: cannot note a gap: last missing seq {last} is before the first {first}")]
    BadGap { path: PathBuf, first: u64, last: u64 },
    /// The file has no summary section (its recorder was killed).
    #[error("{path}: no summary section (the recording was not finished)")]
    Unfinished { path: PathBuf },
    /// The summary section has no statistics record.
    #[error("{path}: the summary section has no statistics")]
    NoStatistics { path: PathBuf },
    /// No channel carries the topic.
    #[error("{path}: no topic /{topic}")]
    NoTopic { path: PathBuf, topic: String },
    /// A channel of the topic that this reader cannot decode (`why`: its encoding or schema).
    #[error("{path}: /{topic}: {why}")]
    Channel { path: PathBuf, topic: String, why: String },
    /// A message that does not decode by its topic's definition.
    #[error("{path}: /{topic}: message {index} (seq {seq}): {source}")]
    Decode { path: PathBuf, topic: String, index: usize, seq: u32, source: DecodeError },
    /// Not an MCAP file, or one cut before its first records.
    #[error("{path}: not an MCAP recording: {why}")]
    NotMcap { path: PathBuf, why: String },
    /// A write failed: the disk is full.
    #[error(transparent)]
    NoSpace(#[from] NoSpace),
}

impl RecordError {
    /// A failed file operation on `path`; a full disk is told apart.
    pub fn io(path: &Path, what: &'static str, source: std::io::Error) -> Self {
        match storage::no_space(path, &source) {
            Some(full) => Self::NoSpace(full),
            None => Self::Io { path: path.to_path_buf(), what, source },
        }
    }
}

/// A `ros2msg` definition this reader does not take.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DefinitionError {
    #[error("message definition line {line}: `{text}`: {why}")]
    Line { line: usize, text: String, why: &'static str },
    #[error("message definition has no fields")]
    NoFields,
}

/// A CDR message that does not match its definition.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("CDR message of {0} bytes has no header")]
    NoHeader(usize),
    #[error("CDR encapsulation {0:02x?} is not little-endian CDR")]
    NotLittleEndian([u8; 4]),
    #[error("CDR message ends inside field `{field}` ({body} body bytes)")]
    Short { field: String, body: usize },
    #[error("field `{field}`: {source}")]
    Text { field: String, source: std::str::Utf8Error },
    #[error("CDR message has {0} bytes after its last field")]
    Trailing(usize),
}

/// The processes report errors as text (their log's last line, the supervisor's message): a
/// recording's error becomes its message there.
impl From<RecordError> for String {
    fn from(e: RecordError) -> Self {
        e.to_string()
    }
}

/// A recorder stopped by its recording: a full disk stops the run (see
/// [`acrl_node::runtime::RoleError::no_space`]), any other error is the recording's, with its source kept.
impl From<RecordError> for acrl_node::runtime::RoleError {
    fn from(e: RecordError) -> Self {
        match e {
            RecordError::NoSpace(full) => Self::NoSpace(full),
            e => Self::Recording(Box::new(e)),
        }
    }
}
