//! Writing a recording: MCAP files of the run's recording (its segments, profile `ros2`; a
//! recorder process writes one, and goes on in another when it has closed [`SEGMENT_CHUNKS`]
//! chunks, [`Recording::roll`]), chunked, with the run's resolved configuration as metadata, one `cdr`
//! channel per topic, every sequence gap the recorder saw as a message of its own, and a
//! summary section written on [`Recording::finish`]. A chunk is closed when its writer says
//! ([`Recording::flush`]) or when it holds [`CHUNK_BYTES`]: what a closed chunk holds is in the
//! file, and a writer killed at any moment loses only the open chunk. Room for what is still to
//! come is allocated ahead of the file's end ([`Recording::out_of_room`]): when the disk has no
//! more to give, the open chunk and the summary still fit, and the file can be finished.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};

use acrl_shared::messages::Stamped;
use acrl_shared::recording::Compression;
use acrl_shared::storage;

use super::error::RecordError;
use super::schema::{GAP_ROS2MSG, GAP_SCHEMA_NAME, Recordable, encode_gap};

/// The MCAP profile of every recording.
pub const PROFILE: &str = "ros2";

/// The topic (without the slash) on which [`Recording::note_gap`] logs each gap.
pub const GAPS_TOPIC: &str = "recording_gaps";

/// The name of the metadata record holding the resolved configuration (key `toml`).
pub const CONFIG_METADATA: &str = "config";

/// The name of the metadata record holding the run description given to [`Recording::create`].
pub const RUN_METADATA: &str = "run";

/// The name of the metadata record [`Recording::finish`] writes (and a recovery, for the
/// segment it finished): `messages` and `dropped` in total; for every topic
/// `<topic>.messages` and `<topic>.dropped`, and, once it has data samples, `<topic>.first_seq`,
/// `<topic>.last_seq` and `<topic>.last_generation` (the first and newest written, end marks
/// left out) and `<topic>.end_seq` (the end mark's, if one was written).
pub const RECORDING_METADATA: &str = "recording";

/// The most bytes of messages a chunk holds before the writer closes it by itself.
pub const CHUNK_BYTES: u64 = 1 << 20;

/// The chunks a file holds before its writer goes on in a new one: the index of a file's
/// chunks, which its summary needs, is kept in memory until it is finished (some 450 bytes a
/// chunk), and so bounded to about a megabyte.
pub const SEGMENT_CHUNKS: u64 = 2048;

/// The room allocated ahead of a recording's end (beyond [`ROOM_PER_CHUNK`] for each chunk
/// closed, which its index in the summary takes): an open chunk of [`CHUNK_BYTES`] with its
/// message index, the summary's fixed part, and what a lockstep loop still sends once the disk
/// is full (see `pace::record_window`).
pub const ROOM_BYTES: u64 = 2 << 20;

/// The room a closed chunk's index takes in the summary, at most.
pub const ROOM_PER_CHUNK: u64 = 256;

/// What a message costs in a chunk beyond its CDR bytes: its record (opcode, length, channel,
/// sequence, log and publish time) and its entry in the chunk's message index.
pub const MESSAGE_OVERHEAD: u64 = 1 + 8 + 2 + 4 + 8 + 8 + 16;

/// Somewhere else every message of a recording also goes as it is written (the live view): it
/// is told of each channel once, then handed each message's CDR bytes. It must not block.
pub trait Mirror {
    /// A channel of the recording: topic with the slash, schema name, `ros2msg` definition.
    fn add_channel(&mut self, topic: &str, schema_name: &str, definition: &str) -> Result<(), MirrorError>;
    /// A message on the `index`-th channel added, with its log time.
    fn log(&mut self, index: usize, cdr: &[u8], log_time_ns: u64);
}

/// Why a mirror could not offer a channel of the recording; the recording stops with it.
#[derive(Debug, thiserror::Error)]
pub enum MirrorError {
    /// The mirror refused the topic's channel (the mirror's own error kept as the source).
    #[error("{mirror}: cannot offer {topic}: {source}")]
    Channel {
        /// Which mirror, as its messages name it (`live view`).
        mirror: &'static str,
        /// The topic, with the slash.
        topic: String,
        /// The mirror's reason.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// A recording's mirror and the mirror's index of each MCAP channel id.
type Mirrored = Option<(Box<dyn Mirror>, BTreeMap<u16, usize>)>;

/// Writes one encoded message to the file, then hands it to the mirror. (A function of the
/// fields it needs, so that callers may hold a borrow of a topic meanwhile.)
fn write_message(
    writer: &mut mcap::Writer<BufWriter<File>>,
    mirror: &mut Mirrored,
    message: &MessageHeader,
    cdr: &[u8],
) -> Result<(), mcap::McapError> {
    writer.write_to_known_channel(message, cdr)?;
    if let Some((mirror, index)) = mirror
        && let Some(&i) = index.get(&message.channel_id)
    {
        mirror.log(i, cdr, message.log_time);
    }
    Ok(())
}

/// A topic registered with [`Recording::add_topic`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TopicId(usize);

/// What a recording holds so far (or held when it was finished).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RecordingSummary {
    /// The file.
    pub path: String,
    /// Messages written per topic (topic without the slash), every registered topic included.
    pub messages: BTreeMap<String, u64>,
    /// Samples missing from the recording: sequence gaps seen plus gaps noted explicitly.
    pub dropped: u64,
}

/// The bookkeeping of one topic.
#[derive(Debug)]
struct Topic {
    /// Without the slash.
    name: String,
    channel: u16,
    schema: u16,
    schema_name: &'static str,
    messages: u64,
    dropped: u64,
    /// The sequence number the next sample should carry, once known.
    next_seq: Option<u64>,
    /// The `(generation, seq)` of the first and of the newest data sample written.
    first: Option<(u32, u64)>,
    last: Option<(u32, u64)>,
    /// The `seq` of the end mark written, if any.
    end_seq: Option<u64>,
}

/// An MCAP recording being written.
///
/// Every data topic is a channel with message encoding `cdr` and a `ros2msg` schema (one per
/// payload type), named `/<topic>`. Each message's log time is when the recorder received the
/// sample, its publish time the sample's `t_pub_ns` and its sequence the sample's `seq`
/// (truncated to 32 bits). Sequence gaps are counted per topic, assuming one publisher per
/// topic whose `seq` grows by one per sample.
///
/// A recording dropped without [`Recording::finish`] still gets its summary section (the
/// `mcap` writer finishes on drop) but not the [`RECORDING_METADATA`] record; a killed process
/// leaves a file readable up to the last [`Recording::flush`].
pub struct Recording {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    /// How each file is written, and the metadata each starts with.
    options: mcap::WriteOptions,
    metadata: [Metadata; 2],
    /// Schema ids by schema name, one per payload type, with their definitions.
    schemas: Vec<(&'static str, u16, &'static str)>,
    topics: Vec<Topic>,
    /// The gap channel, added on the first gap.
    gaps: Option<u16>,
    /// Gaps written and samples missing, in this file.
    gaps_written: u32,
    dropped: u64,
    /// The encoding buffer every write reuses.
    buf: Vec<u8>,
    /// Where messages also go, and the index there of each channel by MCAP channel id.
    mirror: Mirrored,
    /// Bytes of messages written since the last chunk was closed.
    unflushed: u64,
    /// The file again, for its allocation (the writer owns the first handle).
    file: File,
    /// Chunks closed in this file.
    chunks: u64,
    /// Set once the room ahead of the file's end could not be allocated: the disk is full.
    full: Option<storage::NoSpace>,
}

impl Recording {
    /// Creates the file; writes MCAP metadata records: "config" (key "toml" -> the run's
    /// resolved config TOML) and "run" (the map given). Errors name the path.
    pub fn create(
        path: &Path,
        config_toml: &str,
        run: &BTreeMap<String, String>,
    ) -> Result<Self, RecordError> {
        Self::create_with(path, config_toml, run, Compression::None)
    }

    /// As [`Self::create`], with the chunks compressed as `compression` says.
    pub fn create_with(
        path: &Path,
        config_toml: &str,
        run: &BTreeMap<String, String>,
        compression: Compression,
    ) -> Result<Self, RecordError> {
        let compression = match compression {
            Compression::None => None,
            Compression::Zstd => Some(mcap::Compression::Zstd),
        };
        // Profile `ros2`: every channel is `cdr` with a `ros2msg` schema, so ROS 2 tools read it.
        // Chunks are closed here, not by the library: what is durable must be known.
        let options = mcap::WriteOptions::new()
            .profile(PROFILE)
            .compression(compression)
            .chunk_size(None)
            .library(library());
        let config = Metadata {
            name: CONFIG_METADATA.to_string(),
            metadata: BTreeMap::from([("toml".to_string(), config_toml.to_string())]),
        };
        let run = Metadata { name: RUN_METADATA.to_string(), metadata: run.clone() };
        let metadata = [config, run];
        let (writer, file) = open_file(path, &options, &metadata)?;
        let mut rec = Self {
            path: path.to_path_buf(),
            writer,
            options,
            metadata,
            schemas: Vec::new(),
            topics: Vec::new(),
            gaps: None,
            gaps_written: 0,
            dropped: 0,
            buf: Vec::with_capacity(1024),
            mirror: None,
            unflushed: 0,
            file,
            chunks: 0,
            full: None,
        };
        rec.allocate_room()?;
        match rec.full.take() {
            Some(full) => Err(RecordError::NoSpace(full)),
            None => Ok(rec),
        }
    }

    /// Finishes this file (its summary written) and goes on writing into a new one at `path`,
    /// with the same topics under the same channel ids (and so the same mirror): the counts,
    /// gaps and sequences of each file are its own, the gap counting goes on across them.
    /// Returns what the finished file holds.
    pub fn roll(&mut self, path: &Path) -> Result<RecordingSummary, RecordError> {
        let (mut writer, file) = open_file(path, &self.options, &self.metadata)?;
        for (name, id, definition) in &self.schemas {
            writer
                .add_schema_with_id(*id, name, "ros2msg", definition.as_bytes())
                .map_err(|e| mcap_error(path, format!("cannot add schema {name}"), e))?;
        }
        let gap_schema =
            self.schemas.iter().find(|(n, ..)| *n == GAP_SCHEMA_NAME).map_or(0, |(_, id, _)| *id);
        let gaps = self.gaps.map(|channel| (channel, GAPS_TOPIC.to_string(), gap_schema));
        let channels = self.topics.iter().map(|t| (t.channel, t.name.clone(), t.schema)).chain(gaps);
        for (channel, name, schema) in channels {
            writer
                .add_channel_with_id(channel, schema, &format!("/{name}"), "cdr", &BTreeMap::new())
                .map_err(|e| mcap_error(path, format!("cannot add topic /{name}"), e))?;
        }
        let summary = self.summary();
        let facts = self.facts().metadata();
        let old_writer = std::mem::replace(&mut self.writer, writer);
        let old_file = std::mem::replace(&mut self.file, file);
        let old_path = std::mem::replace(&mut self.path, path.to_path_buf());
        close_file(old_writer, old_file, &old_path, &facts, self.chunks)?;
        for t in &mut self.topics {
            (t.messages, t.dropped, t.first, t.last, t.end_seq) = (0, 0, None, None, None);
        }
        (self.gaps_written, self.dropped, self.chunks, self.unflushed) = (0, 0, 0, 0);
        self.allocate_room()?;
        Ok(summary)
    }

    /// Chunks closed in the file being written.
    pub fn chunks(&self) -> u64 {
        self.chunks
    }

    /// Allocates [`ROOM_BYTES`] and the summary's room ahead of the file's end (without
    /// growing the file); on a full disk notes it ([`Self::out_of_room`]). A filesystem
    /// without `fallocate` gets no room: its recordings lose the open chunk on a full disk.
    fn allocate_room(&mut self) -> Result<(), RecordError> {
        use rustix::fs::{FallocateFlags, fallocate};
        let what = "cannot allocate room for the recording";
        let end = self.file.metadata().map_err(|e| RecordError::io(&self.path, what, e))?.len();
        let room = ROOM_BYTES + self.chunks * ROOM_PER_CHUNK;
        match fallocate(&self.file, FallocateFlags::KEEP_SIZE, end, room) {
            Ok(()) => Ok(()),
            Err(e) if e == rustix::io::Errno::OPNOTSUPP => Ok(()),
            Err(e) if e == rustix::io::Errno::NOSPC || e == rustix::io::Errno::DQUOT => {
                self.full.get_or_insert_with(|| storage::NoSpace::at(&self.path));
                Ok(())
            }
            Err(e) => Err(RecordError::io(&self.path, what, e.into())),
        }
    }

    /// The full disk the recording found when it last closed a chunk: its room ahead still
    /// takes what is in flight and the summary ([`Self::finish`]), then the writer must stop.
    pub fn out_of_room(&self) -> Option<&storage::NoSpace> {
        self.full.as_ref()
    }

    /// Sends every message written from now on to `mirror` as well (add it before the topics).
    pub fn mirror_to(&mut self, mirror: Box<dyn Mirror>) {
        self.mirror = Some((mirror, BTreeMap::new()));
    }

    /// Adds a channel to the file and to the mirror.
    fn add_channel(
        &mut self,
        schema: u16,
        topic: &str,
        schema_name: &str,
        definition: &str,
    ) -> Result<u16, RecordError> {
        let channel = self
            .writer
            .add_channel(schema, topic, "cdr", &BTreeMap::new())
            .map_err(|e| self.error(format!("cannot add topic {topic}"), e))?;
        if let Some((mirror, index)) = &mut self.mirror {
            mirror.add_channel(topic, schema_name, definition).map_err(|source| RecordError::Mirror {
                path: self.path.clone(),
                topic: topic.into(),
                source,
            })?;
            index.insert(channel, index.len());
        }
        Ok(channel)
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn error(&self, what: impl Into<String>, source: mcap::McapError) -> RecordError {
        mcap_error(&self.path, what, source)
    }

    fn schema_id(&mut self, name: &'static str, definition: &'static str) -> Result<u16, RecordError> {
        if let Some(&(_, id, _)) = self.schemas.iter().find(|(n, ..)| *n == name) {
            return Ok(id);
        }
        let id = self
            .writer
            .add_schema(name, "ros2msg", definition.as_bytes())
            .map_err(|e| self.error(format!("cannot add schema {name}"), e))?;
        self.schemas.push((name, id, definition));
        Ok(id)
    }

    /// Registers topic (channel) `topic` for payload type T (schema added once per type; channel
    /// message encoding "cdr"). Topic names are given without a leading slash (one is ignored);
    /// they are stored as `/<topic>`. Registering a topic again with the same type returns the
    /// same id; with another type, or as [`GAPS_TOPIC`], it is an error.
    pub fn add_topic<T: Recordable>(&mut self, topic: &str) -> Result<TopicId, RecordError> {
        self.add_schema_topic(topic, T::SCHEMA_NAME, T::ROS2MSG)
    }

    /// Registers a topic of a message that is not a pipeline payload (a standard ROS 2 message
    /// such as `sensor_msgs/msg/JointState`), by its schema name and full `ros2msg` definition;
    /// its messages are written with [`Self::write_encoded`]. Rules as [`Self::add_topic`].
    pub fn add_schema_topic(
        &mut self,
        topic: &str,
        schema_name: &'static str,
        definition: &'static str,
    ) -> Result<TopicId, RecordError> {
        let name = topic.strip_prefix('/').unwrap_or(topic);
        let refused = |why: String| RecordError::Topic { path: self.path.clone(), topic: topic.into(), why };
        if name.is_empty() || name == GAPS_TOPIC {
            return Err(refused("not a free topic name".into()));
        }
        if let Some(i) = self.topics.iter().position(|t| t.name == name) {
            if self.topics[i].schema_name == schema_name {
                return Ok(TopicId(i));
            }
            let held = self.topics[i].schema_name;
            return Err(refused(format!("/{name} already carries {held}")));
        }
        let schema = self.schema_id(schema_name, definition)?;
        let channel = self.add_channel(schema, &format!("/{name}"), schema_name, definition)?;
        self.topics.push(Topic {
            name: name.to_string(),
            channel,
            schema,
            schema_name,
            messages: 0,
            dropped: 0,
            next_seq: None,
            first: None,
            last: None,
            end_seq: None,
        });
        Ok(TopicId(self.topics.len() - 1))
    }

    /// Writes one message of a topic registered with [`Self::add_schema_topic`]: `encode`
    /// appends its CDR bytes; no sequence gap is counted.
    pub fn write_encoded(
        &mut self,
        topic: TopicId,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> Result<(), RecordError> {
        let Some(t) = self.topics.get_mut(topic.0) else {
            return Err(RecordError::UnknownTopic { path: self.path.clone(), id: topic.0 });
        };
        self.buf.clear();
        encode(&mut self.buf);
        let message = MessageHeader {
            channel_id: t.channel,
            sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        if let Err(e) = write_message(&mut self.writer, &mut self.mirror, &message, &self.buf) {
            let name = t.name.clone();
            return Err(self.error(format!("cannot write to /{name}"), e));
        }
        t.messages += 1;
        self.unflushed += self.buf.len() as u64 + MESSAGE_OVERHEAD;
        if self.unflushed >= CHUNK_BYTES {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes a sample of a topic whose sequence numbers are not one publisher's count (the
    /// roles' status, from many processes): no gap is counted for it.
    pub fn write_unsequenced<T: Recordable + Stamped>(
        &mut self,
        topic: TopicId,
        sample: &T,
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        self.topic_mut(topic)?.next_seq = None;
        self.write(topic, sample, log_time_ns)?;
        self.topic_mut(topic)?.next_seq = None;
        Ok(())
    }

    /// Tells the recording which `seq` the next sample of `topic` should carry (e.g. 0 before
    /// a run's first tick, or the first tick missed while the recorder was down), so that
    /// samples missing before it are counted as dropped too.
    pub fn expect_seq(&mut self, topic: TopicId, next_seq: u64) -> Result<(), RecordError> {
        let t = self.topic_mut(topic)?;
        t.next_seq = Some(next_seq);
        Ok(())
    }

    /// Forgets which `seq` the next sample of `topic` should carry: the next one starts the
    /// count again (a newer process that numbers its messages afresh).
    pub fn restart_seq(&mut self, topic: TopicId) -> Result<(), RecordError> {
        self.topic_mut(topic)?.next_seq = None;
        Ok(())
    }

    fn topic_mut(&mut self, topic: TopicId) -> Result<&mut Topic, RecordError> {
        match self.topics.get_mut(topic.0) {
            Some(t) => Ok(t),
            None => Err(RecordError::UnknownTopic { path: self.path.clone(), id: topic.0 }),
        }
    }

    /// Writes one sample: log_time = `log_time_ns` (when the recorder received it),
    /// publish_time = the header's `t_pub_ns`; the MCAP message sequence = the header's `seq`
    /// (truncated to u32). A sample whose `seq` is above the expected one (the previous + 1,
    /// or the one given to [`Self::expect_seq`]) is a gap, written as [`Self::note_gap`] does
    /// before the sample; the first sample of a topic with no expectation starts the count at
    /// its `seq`; a `seq` at or below the previous one (a restarted publisher) adds nothing
    /// and restarts the count.
    ///
    /// Allocates nothing once warmed up: the encoding buffer is reused (the `mcap` writer grows
    /// its per-chunk indexes amortized).
    pub fn write<T: Recordable + Stamped>(
        &mut self,
        topic: TopicId,
        sample: &T,
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        let Some(t) = self.topics.get_mut(topic.0) else {
            return Err(RecordError::UnknownTopic { path: self.path.clone(), id: topic.0 });
        };
        if t.schema_name != T::SCHEMA_NAME {
            return Err(RecordError::WrongType {
                path: self.path.clone(),
                topic: t.name.clone(),
                sample: T::SCHEMA_NAME,
                held: t.schema_name,
            });
        }
        let header = *Recordable::header(sample);
        if let Some(expected) = t.next_seq
            && header.seq > expected
        {
            self.note_gap(topic, expected, header.seq - 1, log_time_ns)?;
        }
        self.write_encoded(topic, header.seq as u32, log_time_ns, header.t_pub_ns, |out| {
            sample.encode_cdr(out)
        })?;
        let t = &mut self.topics[topic.0];
        t.next_seq = Some(header.seq.wrapping_add(1));
        if header.is_end() {
            t.end_seq = Some(header.seq);
        } else if !header.is_warmup() {
            let key = (Stamped::generation(sample), header.seq);
            t.first.get_or_insert(key);
            t.last = Some(key);
        }
        Ok(())
    }

    /// Records a gap explicitly (e.g. the recorder itself was down): adds the samples
    /// `first_missing_seq..=last_missing_seq` to `dropped` and writes a message on
    /// "/recording_gaps" (schema `acrl_msgs/msg/RecordingGap`: `topic`, `first_missing`,
    /// `last_missing`, `missing`, `dropped_total`). The topic then expects
    /// `last_missing_seq + 1` next (if it expected less), so the gap is not counted twice.
    pub fn note_gap(
        &mut self,
        topic: TopicId,
        first_missing_seq: u64,
        last_missing_seq: u64,
        log_time_ns: u64,
    ) -> Result<(), RecordError> {
        if last_missing_seq < first_missing_seq {
            return Err(RecordError::BadGap {
                path: self.path.clone(),
                first: first_missing_seq,
                last: last_missing_seq,
            });
        }
        self.topic_mut(topic)?;
        let channel = match self.gaps {
            Some(channel) => channel,
            None => {
                let schema = self.schema_id(GAP_SCHEMA_NAME, GAP_ROS2MSG)?;
                let channel =
                    self.add_channel(schema, &format!("/{GAPS_TOPIC}"), GAP_SCHEMA_NAME, GAP_ROS2MSG)?;
                self.gaps = Some(channel);
                channel
            }
        };
        let missing = last_missing_seq - first_missing_seq + 1;
        let t = &mut self.topics[topic.0];
        t.dropped += missing;
        let after = last_missing_seq.wrapping_add(1);
        if t.next_seq.is_none_or(|next| next < after) {
            t.next_seq = Some(after);
        }
        self.dropped += missing;
        self.buf.clear();
        encode_gap(&mut self.buf, &t.name, first_missing_seq, last_missing_seq, missing, self.dropped);
        let message = MessageHeader {
            channel_id: channel,
            sequence: self.gaps_written,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        write_message(&mut self.writer, &mut self.mirror, &message, &self.buf)
            .map_err(|e| self.error(format!("cannot write to /{GAPS_TOPIC}"), e))?;
        self.gaps_written += 1;
        Ok(())
    }

    /// Closes the open chunk and hands the file everything written so far: a writer killed
    /// after this loses none of it.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.writer.flush().map_err(|e| self.error("cannot write the recording", e))?;
        self.unflushed = 0;
        self.chunks += 1;
        self.allocate_room()
    }

    /// Bytes of messages written since the last chunk was closed.
    pub fn unflushed_bytes(&self) -> u64 {
        self.unflushed
    }

    /// What one topic holds so far.
    pub fn topic_facts(&self, topic: TopicId) -> Option<TopicFacts> {
        let t = self.topics.get(topic.0)?;
        Some(TopicFacts {
            messages: t.messages,
            dropped: t.dropped,
            first: t.first,
            last: t.last,
            end_seq: t.end_seq,
        })
    }

    /// Messages written and samples dropped so far on one topic.
    pub fn topic_counts(&self, topic: TopicId) -> Option<(u64, u64)> {
        self.topics.get(topic.0).map(|t| (t.messages, t.dropped))
    }

    /// Writes the [`RECORDING_METADATA`] record and the summary section (so readers need no
    /// linear scan) and closes the file.
    pub fn finish(self) -> Result<RecordingSummary, RecordError> {
        let summary = self.summary();
        let facts = self.facts().metadata();
        let Self { writer, file, path, chunks, .. } = self;
        close_file(writer, file, &path, &facts, chunks)?;
        Ok(summary)
    }

    /// What the file being written holds so far.
    fn facts(&self) -> SegmentFacts {
        let mut facts = SegmentFacts { dropped: self.dropped, ..SegmentFacts::default() };
        for (i, t) in self.topics.iter().enumerate() {
            facts
                .topics
                .insert(t.name.clone(), self.topic_facts(TopicId(i)).expect("a topic of this recording"));
        }
        if self.gaps.is_some() {
            let gaps = TopicFacts { messages: u64::from(self.gaps_written), ..TopicFacts::default() };
            facts.topics.insert(GAPS_TOPIC.to_string(), gaps);
        }
        facts
    }

    /// Counts so far: messages per topic (the gap topic included once it exists) and dropped.
    pub fn summary(&self) -> RecordingSummary {
        let mut messages: BTreeMap<String, u64> =
            self.topics.iter().map(|t| (t.name.clone(), t.messages)).collect();
        if self.gaps.is_some() {
            messages.insert(GAPS_TOPIC.to_string(), u64::from(self.gaps_written));
        }
        RecordingSummary { path: self.path.display().to_string(), messages, dropped: self.dropped }
    }
}

/// Creates the file at `path` (never over another: each writer has a file of its own) and its
/// writer, with `metadata` written first.
fn open_file(
    path: &Path,
    options: &mcap::WriteOptions,
    metadata: &[Metadata],
) -> Result<(mcap::Writer<BufWriter<File>>, File), RecordError> {
    let what = "cannot create the recording";
    let file = File::options()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| RecordError::io(path, what, e))?;
    let room = file.try_clone().map_err(|e| RecordError::io(path, what, e))?;
    let mut writer = options
        .clone()
        .create(BufWriter::with_capacity(1 << 16, file))
        .map_err(|e| mcap_error(path, "cannot start the recording", e))?;
    for record in metadata {
        writer.write_metadata(record).map_err(|e| mcap_error(path, "cannot write metadata", e))?;
    }
    writer.flush().map_err(|e| mcap_error(path, "cannot write the recording", e))?;
    Ok((writer, room))
}

/// Writes the [`RECORDING_METADATA`] record `facts` and the summary section (so readers need
/// no linear scan), syncs the file and gives back the room allocated ahead of its end.
fn close_file(
    mut writer: mcap::Writer<BufWriter<File>>,
    room: File,
    path: &Path,
    facts: &Metadata,
    chunks: u64,
) -> Result<(), RecordError> {
    writer.write_metadata(facts).map_err(|e| mcap_error(path, "cannot write metadata", e))?;
    writer.finish().map_err(|e| mcap_error(path, "cannot finish the recording", e))?;
    let what = "cannot finish the recording";
    let file = writer.into_inner().into_inner().map_err(|e| RecordError::io(path, what, e.into_error()))?;
    file.sync_all().map_err(|e| RecordError::io(path, what, e))?;
    if let Ok(end) = room.metadata().map(|m| m.len()) {
        let flags = rustix::fs::FallocateFlags::PUNCH_HOLE | rustix::fs::FallocateFlags::KEEP_SIZE;
        let _ = rustix::fs::fallocate(&room, flags, end, ROOM_BYTES + chunks * ROOM_PER_CHUNK);
    }
    Ok(())
}

/// The `library` field of the files this build writes.
pub fn library() -> String {
    format!("acrl {} ({})", env!("CARGO_PKG_VERSION"), mcap::LIBRARY_IDENTIFIER)
}

/// An error of the `mcap` library about `path`; a full disk is told apart.
pub(crate) fn mcap_error(path: &Path, what: impl Into<String>, source: mcap::McapError) -> RecordError {
    match source {
        mcap::McapError::Io(e) => match storage::no_space(path, &e) {
            Some(full) => RecordError::NoSpace(full),
            None => RecordError::Mcap {
                path: path.to_path_buf(),
                what: what.into(),
                source: mcap::McapError::Io(e),
            },
        },
        source => RecordError::Mcap { path: path.to_path_buf(), what: what.into(), source },
    }
}

/// What one topic of a segment holds, as its [`RECORDING_METADATA`] record says.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TopicFacts {
    pub messages: u64,
    pub dropped: u64,
    /// The `(generation, seq)` of the first and of the newest data sample (end marks aside).
    pub first: Option<(u32, u64)>,
    pub last: Option<(u32, u64)>,
    /// The `seq` of its end mark, if one was written.
    pub end_seq: Option<u64>,
}

/// What a segment holds: per topic (without the slash) and the samples it found missing.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SegmentFacts {
    pub topics: BTreeMap<String, TopicFacts>,
    pub dropped: u64,
}

impl SegmentFacts {
    /// The [`RECORDING_METADATA`] record of these facts.
    pub fn metadata(&self) -> Metadata {
        let mut m = BTreeMap::new();
        let total: u64 = self.topics.values().map(|t| t.messages).sum();
        m.insert("messages".to_string(), total.to_string());
        m.insert("dropped".to_string(), self.dropped.to_string());
        for (name, t) in &self.topics {
            m.insert(format!("{name}.messages"), t.messages.to_string());
            if name != GAPS_TOPIC {
                m.insert(format!("{name}.dropped"), t.dropped.to_string());
            }
            if let (Some(first), Some(last)) = (t.first, t.last) {
                m.insert(format!("{name}.first_seq"), first.1.to_string());
                m.insert(format!("{name}.last_seq"), last.1.to_string());
                m.insert(format!("{name}.last_generation"), last.0.to_string());
            }
            if let Some(end) = t.end_seq {
                m.insert(format!("{name}.end_seq"), end.to_string());
            }
        }
        Metadata { name: RECORDING_METADATA.to_string(), metadata: m }
    }

    /// The facts a [`RECORDING_METADATA`] record gives; `None` if it does not say how many
    /// messages and samples missing it holds.
    pub fn from_metadata(m: &BTreeMap<String, String>) -> Option<Self> {
        let number = |key: &str| m.get(key).and_then(|v| v.parse::<u64>().ok());
        let dropped = number("dropped")?;
        let mut topics = BTreeMap::new();
        for key in m.keys() {
            let Some(name) = key.strip_suffix(".messages") else { continue };
            let at = |field: &str| number(&format!("{name}.{field}"));
            let last_generation = at("last_generation").and_then(|g| u32::try_from(g).ok()).unwrap_or(0);
            let facts = TopicFacts {
                messages: at("messages")?,
                dropped: at("dropped").unwrap_or(0),
                first: at("first_seq").map(|s| (0, s)),
                last: at("last_seq").map(|s| (last_generation, s)),
                end_seq: at("end_seq"),
            };
            topics.insert(name.to_string(), facts);
        }
        Some(Self { topics, dropped })
    }
}
