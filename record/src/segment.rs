//! A run's recording as segments. Each recorder process writes files of its own: the run's
//! first `recording.mcap`, every later one (a restart, a resumed run) `recording-<generation>.mcap`,
//! and a recorder that goes on in a new file after [`super::writer::SEGMENT_CHUNKS`] chunks
//! `recording-<generation>-<part>.mcap`; together, in that order, they are the run's
//! recording, each tick in exactly one of them.
//! This module lists a run's segments, reads what each holds from its summary (its
//! [`RECORDING_METADATA`] record), finishes a segment whose writer died ([`recover`]: every
//! complete chunk kept, the summary and its indexes written, as the MCAP CLI's `recover`
//! does) and reads the segments of a run as one recording.

use super::decode::MessageDefinition;
use super::error::RecordError;
use super::read::{TopicData, read_present};
use super::schema::{GAP_ROS2MSG, Recordable};
use super::writer::{GAPS_TOPIC, RECORDING_METADATA, SegmentFacts, TopicFacts, library, mcap_error};
use acrl_shared::messages::{Header, HumanFeedback};
use acrl_shared::storage;
use mcap::records::{Metadata, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions, SummaryReadEvent, SummaryReader};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// The first segment of a run: its first recorder's file.
pub const FIRST_SEGMENT: &str = "recording.mcap";

/// The name of the metadata record a recovery adds to the segment it finished: `kept_bytes`,
/// `lost_bytes` (the unfinished chunk and whatever followed it), `chunks`, `messages`, `by`.
pub const RECOVERED_METADATA: &str = "recovered";

/// The segment a recorder of `generation` writes in run folder `dir`: the first segment if the
/// run has none yet, else one named by its generation (which no other recorder shares).
pub fn segment_path(dir: &Path, generation: u32) -> PathBuf {
    let first = dir.join(FIRST_SEGMENT);
    if first.exists() { dir.join(format!("recording-{generation}.mcap")) } else { first }
}

/// The file in which the recorder of `generation`, which began in `first` (its
/// [`segment_path`]), goes on after `part` files.
pub fn part_path(first: &Path, generation: u32, part: u32) -> PathBuf {
    first.with_file_name(format!("recording-{generation}-{part}.mcap"))
}

/// The generation and part in a segment's file name; the first segment comes before every
/// other.
fn order(name: &str) -> Option<(i64, u32)> {
    if name == FIRST_SEGMENT {
        return Some((-1, 0));
    }
    let rest = name.strip_prefix("recording-")?.strip_suffix(".mcap")?;
    let (generation, part) = rest.split_once('-').unwrap_or((rest, "0"));
    Some((i64::from(generation.parse::<u32>().ok()?), part.parse().ok()?))
}

/// The segments of run folder `dir`, in the order they were written.
pub fn segments(dir: &Path) -> Vec<PathBuf> {
    let mut found: Vec<((i64, u32), PathBuf)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| Some((order(&e.file_name().to_string_lossy())?, e.path())))
        .collect();
    found.sort();
    found.into_iter().map(|(_, p)| p).collect()
}

/// The segments of the recording `path` names: a run folder's, or, for a run's first segment
/// (`recording.mcap`), it and the segments beside it; any other file is a recording alone.
pub fn run_segments(path: &Path) -> Vec<PathBuf> {
    if path.is_dir() {
        return segments(path);
    }
    match (path.file_name(), path.parent()) {
        (Some(name), Some(dir)) if name == FIRST_SEGMENT => {
            let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
            segments(dir)
        }
        _ => vec![path.to_path_buf()],
    }
}

/// Removes what a recovery killed before its rename left in `dir`: its temporary files.
pub fn remove_unfinished_recoveries(dir: &Path) {
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if storage::is_temp_name(&name) && name.contains(".mcap.") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

fn open(path: &Path) -> Result<File, RecordError> {
    File::open(path).map_err(|e| RecordError::io(path, "cannot read the recording", e))
}

/// The summary section of `path`, read from the file's end without reading the data section;
/// `None` if the file was not finished (no footer, or a damaged one).
pub fn summary(path: &Path) -> Result<Option<mcap::Summary>, RecordError> {
    let mut file = open(path)?;
    let len = file.metadata().map_err(|e| RecordError::io(path, "cannot read the recording", e))?.len();
    let options = mcap::sans_io::SummaryReaderOptions::default().with_file_size(len);
    let mut reader = SummaryReader::new_with_options(options);
    while let Some(event) = reader.next_event() {
        let io = |e| RecordError::io(path, "cannot read the recording", e);
        match event {
            Ok(SummaryReadEvent::ReadRequest(n)) => {
                let got = file.read(reader.insert(n)).map_err(io)?;
                reader.notify_read(got);
            }
            Ok(SummaryReadEvent::SeekRequest(to)) => {
                let at = file.seek(to).map_err(io)?;
                reader.notify_seeked(at);
            }
            // A footer that is missing or damaged: the file was not finished.
            Err(_) => return Ok(None),
        }
    }
    Ok(reader.finish())
}

/// Reads the metadata record `index` points at in `file`.
pub fn metadata_at(
    path: &Path,
    file: &mut File,
    index: &mcap::records::MetadataIndex,
) -> Result<Metadata, RecordError> {
    let io = |e| RecordError::io(path, "cannot read the recording", e);
    let mut bytes = vec![0u8; usize::try_from(index.length).unwrap_or(0)];
    file.seek(SeekFrom::Start(index.offset)).map_err(io)?;
    file.read_exact(&mut bytes).map_err(io)?;
    let what = format!("cannot read metadata `{}`", index.name);
    match mcap::read::LinearReader::sans_magic(&bytes).next() {
        Some(Ok(Record::Metadata(m))) => Ok(m),
        Some(Err(e)) => Err(mcap_error(path, what, e)),
        _ => Err(mcap_error(path, what, mcap::McapError::BadIndex)),
    }
}

/// One segment of a run's recording, as its summary says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Segment {
    /// The file.
    pub path: PathBuf,
    /// What it holds.
    pub facts: SegmentFacts,
    /// Its writer finished it: nothing of what that recorder received is missing from it. A
    /// recovered segment lost its writer's unfinished chunk (which, in a lockstep run, the next
    /// segment holds).
    pub complete: bool,
}

impl Segment {
    /// The first and last tick of the run it holds (of `/joint_state`, end marks aside).
    pub fn ticks(&self) -> Option<(u64, u64)> {
        let js = self.facts.topics.get("joint_state")?;
        Some((js.first?.1, js.last?.1))
    }
}

/// Reads what the finished segment `path` holds; an error if it is not finished (see
/// [`finish`]) or was not written by acrl.
pub fn read_segment(path: &Path) -> Result<Segment, RecordError> {
    let summary = summary(path)?.ok_or_else(|| RecordError::Unfinished { path: path.to_path_buf() })?;
    let mut file = open(path)?;
    let mut facts = None;
    let mut recovered = false;
    for index in &summary.metadata_indexes {
        if index.name == RECORDING_METADATA {
            facts = SegmentFacts::from_metadata(&metadata_at(path, &mut file, index)?.metadata);
        } else if index.name == RECOVERED_METADATA {
            recovered = true;
        }
    }
    let facts = facts.ok_or_else(|| RecordError::NotMcap {
        path: path.to_path_buf(),
        why: format!("no `{RECORDING_METADATA}` metadata: not a segment of an acrl run"),
    })?;
    Ok(Segment { path: path.to_path_buf(), facts, complete: !recovered })
}

/// What [`recover`] kept of a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recovery {
    /// Complete chunks kept.
    pub chunks: u32,
    /// Messages in them.
    pub messages: u64,
    /// Bytes of the file up to the end of the last record kept.
    pub kept_bytes: u64,
    /// Bytes after it: the unfinished chunk, or whatever was cut or damaged.
    pub lost_bytes: u64,
    /// Why reading stopped there (`None`: at the data section's end).
    pub stopped: Option<String>,
}

/// What [`finish`] found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Finished {
    /// Its writer had finished it.
    Whole,
    /// Finished now, as [`recover`] says.
    Recovered(Recovery),
    /// Removed: its writer was killed before it wrote the file's header, so it held nothing.
    Empty,
}

/// The most bytes a segment's writer has written before its header is in the file: the
/// header and the run's metadata go out together, in its first write.
const HEADERLESS_MOST: u64 = 64 * 1024;

/// Finishes the segment `path` in place if its writer did not ([`recover`]); removes it if the
/// writer died before it wrote the header (a file of a few bytes at most, which holds nothing).
pub fn finish(path: &Path) -> Result<Finished, RecordError> {
    if summary(path)?.is_some() {
        return Ok(Finished::Whole);
    }
    match recover(path, path) {
        Ok(r) => Ok(Finished::Recovered(r)),
        Err(RecordError::NotMcap { .. })
            if std::fs::metadata(path).is_ok_and(|m| m.len() < HEADERLESS_MOST) =>
        {
            std::fs::remove_file(path).map_err(|e| RecordError::io(path, "cannot remove", e))?;
            Ok(Finished::Empty)
        }
        Err(e) => Err(e),
    }
}

/// The bookkeeping of one channel while a file is recovered.
#[derive(Default)]
struct Tally {
    topic: String,
    /// Its schema's definition, if it is one whose messages carry the pipeline's header.
    definition: Option<MessageDefinition>,
    /// Whether its messages are keyed by their sender's generation too (the feedback topic).
    by_generation: bool,
    messages: u64,
    first: Option<Vec<u8>>,
    last: Vec<u8>,
    before_last: Vec<u8>,
}

/// A message's `(generation, seq)` and whether it is an end mark, by the definition.
fn key_of(t: &Tally, data: &[u8]) -> Option<((u32, u64), bool)> {
    let def = t.definition.as_ref()?;
    let values = def.decode(data).ok()?;
    let field = |name: &str| def.position(name, &values.lens).and_then(|i| values.values[i].as_u64());
    let generation = if t.by_generation { field("generation").unwrap_or(0) as u32 } else { 0 };
    let flags = field("flags")?;
    Some(((generation, field("seq")?), flags & u64::from(Header::END) != 0))
}

/// Writes the complete chunks of `src` (and its header and metadata) into `dst` as a finished
/// MCAP file: its records are read in order up to the first that is incomplete or damaged (a
/// killed writer's open chunk, whose length was never written; the place a copy was cut),
/// every message of the chunks before it is written again, with its channel and schema under
/// the same ids, and the summary, its indexes and the end magic follow. The file is written
/// under a temporary name and renamed over `dst` (which may be `src`) once synced: a process
/// killed meanwhile leaves `src` as it was. `dst` also gets the [`RECORDING_METADATA`] record of
/// what it holds (unless `src` had one) and a [`RECOVERED_METADATA`] record.
pub fn recover(src: &Path, dst: &Path) -> Result<Recovery, RecordError> {
    let temp = storage::temp_path(dst);
    let recovered = recover_through(src, dst, &temp);
    if recovered.is_err() {
        // A recovery that failed leaves nothing behind.
        let _ = std::fs::remove_file(&temp);
    }
    recovered
}

fn recover_through(src: &Path, dst: &Path, temp: &Path) -> Result<Recovery, RecordError> {
    let mut input = open(src)?;
    let len = input.metadata().map_err(|e| RecordError::io(src, "cannot read the recording", e))?.len();
    let options = LinearReaderOptions::default()
        .with_emit_chunks(true)
        .with_skip_end_magic(true)
        .with_record_length_limit(usize::try_from(len).unwrap_or(usize::MAX));
    let mut reader = LinearReader::new_with_options(options);
    let mut out = Output { path: dst.to_path_buf(), temp: temp.to_path_buf(), ..Output::default() };
    // The magic, then one record after another: a record's opcode and length take 9 bytes.
    let mut offset = mcap::MAGIC.len() as u64;
    let mut kept = offset;
    let mut stopped = None;
    let mut saw_header = false;
    loop {
        let event = match reader.next_event() {
            None => break,
            Some(Err(e)) => {
                stopped = Some(e.to_string());
                break;
            }
            Some(Ok(event)) => event,
        };
        match event {
            LinearReadEvent::ReadRequest(n) => {
                let got = input
                    .read(reader.insert(n))
                    .map_err(|e| RecordError::io(src, "cannot read the recording", e))?;
                reader.notify_read(got);
            }
            LinearReadEvent::Record { opcode, data } => {
                offset += 9 + data.len() as u64;
                let record = match mcap::parse_record(opcode, data) {
                    Ok(r) => r,
                    Err(e) => {
                        stopped = Some(e.to_string());
                        break;
                    }
                };
                match record {
                    Record::Header(h) => {
                        saw_header = true;
                        out.header = Some(h);
                    }
                    Record::Chunk { header, data } => {
                        // A chunk is kept whole or not at all.
                        let inner: Result<Vec<Record>, _> =
                            mcap::read::ChunkReader::new(header.clone(), &data).and_then(|r| r.collect());
                        match inner {
                            Ok(records) => out.chunk(&header.compression, records)?,
                            Err(e) => {
                                stopped = Some(format!("a damaged chunk: {e}"));
                                break;
                            }
                        }
                    }
                    Record::Metadata(m) => out.metadata(m)?,
                    Record::Schema { header, data } => out.schema(&header, &data)?,
                    Record::Channel(c) => out.channel(&c)?,
                    Record::Attachment { header, data, .. } => out.attachment(header, &data)?,
                    Record::DataEnd(_) => {
                        kept = offset;
                        break;
                    }
                    _ => {}
                }
                kept = offset;
            }
        }
    }
    if !saw_header {
        let why = stopped.unwrap_or_else(|| "no header record".into());
        return Err(RecordError::NotMcap { path: src.to_path_buf(), why });
    }
    let recovery = Recovery {
        chunks: out.chunks,
        messages: out.messages,
        kept_bytes: kept,
        lost_bytes: len - kept,
        stopped,
    };
    drop(input);
    out.finish(&recovery)?;
    Ok(recovery)
}

/// The file a recovery writes, and what it has seen so far.
#[derive(Default)]
struct Output {
    path: PathBuf,
    temp: PathBuf,
    header: Option<mcap::records::Header>,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    /// Metadata seen before the writer exists (it needs the first chunk's compression).
    pending: Vec<Metadata>,
    had_facts: bool,
    /// The `ros2msg` text of each schema (empty for another encoding).
    schemas: BTreeMap<u16, String>,
    /// The schemas whose messages are keyed by their sender's generation too (feedback).
    by_generation: std::collections::BTreeSet<u16>,
    channels: BTreeMap<u16, Tally>,
    gaps: BTreeMap<String, u64>,
    chunks: u32,
    messages: u64,
}

impl Output {
    /// The writer, made on the first chunk with its compression, or at the end.
    fn writer(&mut self, compression: &str) -> Result<&mut mcap::Writer<BufWriter<File>>, RecordError> {
        if self.writer.is_none() {
            let h = self
                .header
                .clone()
                .unwrap_or(mcap::records::Header { profile: String::new(), library: String::new() });
            let compression = match compression {
                "zstd" => Some(mcap::Compression::Zstd),
                _ => None,
            };
            let file = File::create(&self.temp)
                .map_err(|e| RecordError::io(&self.path, "cannot write the recovered recording", e))?;
            let options = mcap::WriteOptions::new()
                .profile(h.profile)
                .compression(compression)
                .library(format!("{}; finished by {}", h.library, library()));
            let path = &self.path;
            let mut writer = options
                .create(BufWriter::with_capacity(1 << 16, file))
                .map_err(|e| mcap_error(path, "cannot write the recovered recording", e))?;
            for m in &self.pending {
                writer.write_metadata(m).map_err(|e| mcap_error(path, "cannot write metadata", e))?;
            }
            self.pending.clear();
            self.writer = Some(writer);
        }
        Ok(self.writer.as_mut().expect("made above"))
    }

    fn metadata(&mut self, m: Metadata) -> Result<(), RecordError> {
        self.had_facts |= m.name == RECORDING_METADATA;
        match &mut self.writer {
            Some(w) => w.write_metadata(&m).map_err(|e| mcap_error(&self.path, "cannot write metadata", e)),
            None => {
                self.pending.push(m);
                Ok(())
            }
        }
    }

    fn schema(&mut self, h: &mcap::records::SchemaHeader, data: &[u8]) -> Result<(), RecordError> {
        if self.schemas.contains_key(&h.id) {
            return Ok(());
        }
        self.writer("")?
            .add_schema_with_id(h.id, &h.name, &h.encoding, data)
            .map_err(|e| mcap_error(&self.path, format!("cannot add schema {}", h.name), e))?;
        let text = (h.encoding == "ros2msg").then(|| String::from_utf8_lossy(data).into_owned());
        self.schemas.insert(h.id, text.unwrap_or_default());
        if h.name == HumanFeedback::SCHEMA_NAME {
            self.by_generation.insert(h.id);
        }
        Ok(())
    }

    fn channel(&mut self, c: &mcap::records::Channel) -> Result<(), RecordError> {
        if self.channels.contains_key(&c.id) {
            return Ok(());
        }
        self.writer("")?
            .add_channel_with_id(c.id, c.schema_id, &c.topic, &c.message_encoding, &c.metadata)
            .map_err(|e| mcap_error(&self.path, format!("cannot add topic {}", c.topic), e))?;
        let text = self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
        // Only the pipeline's own payloads carry its header (`seq`, `flags`).
        let definition = MessageDefinition::parse(&text)
            .ok()
            .filter(|d| d.position("seq", &[]).is_some() && d.position("flags", &[]).is_some());
        let tally = Tally {
            topic: c.topic.strip_prefix('/').unwrap_or(&c.topic).to_string(),
            definition,
            by_generation: self.by_generation.contains(&c.schema_id),
            ..Tally::default()
        };
        self.channels.insert(c.id, tally);
        Ok(())
    }

    fn attachment(&mut self, h: mcap::records::AttachmentHeader, data: &[u8]) -> Result<(), RecordError> {
        let attachment = mcap::Attachment {
            log_time: h.log_time,
            create_time: h.create_time,
            name: h.name,
            media_type: h.media_type,
            data: std::borrow::Cow::Borrowed(data),
        };
        self.writer("")?
            .attach(&attachment)
            .map_err(|e| mcap_error(&self.path, "cannot write an attachment", e))
    }

    /// Writes the records of one complete chunk.
    fn chunk(&mut self, compression: &str, records: Vec<Record>) -> Result<(), RecordError> {
        self.writer(compression)?;
        for record in records {
            match record {
                Record::Schema { header, data } => self.schema(&header, &data)?,
                Record::Channel(c) => self.channel(&c)?,
                Record::Message { header, data } => {
                    let path = self.path.clone();
                    let writer = self.writer.as_mut().expect("made above");
                    writer
                        .write_to_known_channel(&header, &data)
                        .map_err(|e| mcap_error(&path, "cannot write a message", e))?;
                    self.messages += 1;
                    let Some(t) = self.channels.get_mut(&header.channel_id) else { continue };
                    t.messages += 1;
                    if t.topic == GAPS_TOPIC {
                        if let Some((topic, missing)) = gap_of(&data) {
                            *self.gaps.entry(topic).or_default() += missing;
                        }
                        continue;
                    }
                    if t.definition.is_some() {
                        t.first.get_or_insert_with(|| data.to_vec());
                        std::mem::swap(&mut t.before_last, &mut t.last);
                        t.last.clear();
                        t.last.extend_from_slice(&data);
                    }
                }
                _ => {}
            }
        }
        self.chunks += 1;
        Ok(())
    }

    /// What the kept messages hold, as the writer would have said.
    fn facts(&self) -> SegmentFacts {
        let mut facts = SegmentFacts { dropped: self.gaps.values().sum(), ..SegmentFacts::default() };
        for t in self.channels.values() {
            let mut f = TopicFacts {
                messages: t.messages,
                dropped: *self.gaps.get(&t.topic).unwrap_or(&0),
                ..TopicFacts::default()
            };
            let last = t.messages.checked_sub(1).and_then(|_| key_of(t, &t.last));
            let data_last = match last {
                Some((key, true)) => {
                    f.end_seq = Some(key.1);
                    (t.messages >= 2).then(|| key_of(t, &t.before_last)).flatten().filter(|(_, end)| !end)
                }
                other => other,
            };
            f.last = data_last.map(|(key, _)| key);
            f.first = t.first.as_deref().and_then(|d| key_of(t, d)).filter(|(_, end)| !end).map(|(k, _)| k);
            if f.last.is_none() {
                f.first = None;
            }
            *facts.topics.entry(t.topic.clone()).or_default() = f;
        }
        facts
    }

    fn finish(mut self, recovery: &Recovery) -> Result<(), RecordError> {
        let facts = (!self.had_facts).then(|| self.facts().metadata());
        let report = Metadata {
            name: RECOVERED_METADATA.to_string(),
            metadata: BTreeMap::from([
                ("kept_bytes".to_string(), recovery.kept_bytes.to_string()),
                ("lost_bytes".to_string(), recovery.lost_bytes.to_string()),
                ("chunks".to_string(), recovery.chunks.to_string()),
                ("messages".to_string(), recovery.messages.to_string()),
                ("by".to_string(), library()),
            ]),
        };
        let path = self.path.clone();
        let writer = self.writer("")?;
        for m in facts.iter().chain([&report]) {
            writer.write_metadata(m).map_err(|e| mcap_error(&path, "cannot write metadata", e))?;
        }
        writer.finish().map_err(|e| mcap_error(&path, "cannot finish the recovered recording", e))?;
        let writer = self.writer.take().expect("made above");
        let what = "cannot write the recovered recording";
        let file =
            writer.into_inner().into_inner().map_err(|e| RecordError::io(&path, what, e.into_error()))?;
        file.sync_all().map_err(|e| RecordError::io(&path, what, e))?;
        std::fs::rename(&self.temp, &path).map_err(|e| RecordError::io(&path, what, e))?;
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        storage::sync_dir(dir).map_err(|e| RecordError::io(&path, what, e))
    }
}

/// The topic and the number of samples missing of a gap message.
fn gap_of(data: &[u8]) -> Option<(String, u64)> {
    let def = MessageDefinition::parse(GAP_ROS2MSG).ok()?;
    let decoded = def.decode(data).ok()?;
    let value = |name: &str| def.position(name, &decoded.lens).map(|i| &decoded.values[i]);
    let topic = value("topic")?.as_str()?.to_string();
    Some((topic, value("missing")?.as_u64()?))
}

/// Reads the topics of a recording made of `segments` (in order) as one: each topic's
/// messages of every segment, one after another (a segment without the topic adds none);
/// `complete` only if every segment is. A topic that no segment has is an error.
pub fn read_segments(
    segments: &[PathBuf],
    topics: &[&str],
) -> Result<BTreeMap<String, TopicData>, RecordError> {
    let mut all: BTreeMap<String, TopicData> = BTreeMap::new();
    let mut complete = true;
    for path in segments {
        let part = read_present(path, topics)?;
        complete &= part.values().all(|d| d.complete);
        for (name, data) in part {
            match all.get_mut(&name) {
                None => {
                    all.insert(name.to_string(), data);
                }
                Some(held) => {
                    if held.definition != data.definition {
                        return Err(RecordError::Channel {
                            path: path.clone(),
                            topic: name.to_string(),
                            why: "another definition than the earlier segments'".into(),
                        });
                    }
                    held.messages.extend(data.messages);
                }
            }
        }
    }
    let first = segments.first().cloned().unwrap_or_default();
    for name in topics.iter().map(|t| t.strip_prefix('/').unwrap_or(t)) {
        let data = all
            .get_mut(name)
            .ok_or_else(|| RecordError::NoTopic { path: first.clone(), topic: name.into() })?;
        data.complete = complete;
    }
    Ok(all)
}
