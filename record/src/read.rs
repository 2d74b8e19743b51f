//! Reading a recording back, for the tests and for `acrl report`: the summary section (message
//! counts, metadata) and, per topic, every message's times and named field values, decoded by
//! the `ros2msg` definition stored in the file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::decode::{MessageDefinition, Value};
use super::error::RecordError;
use super::writer::RECORDING_METADATA;

/// What the summary section of a finished recording says.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadBack {
    /// The file.
    pub path: String,
    /// Messages per topic (without the slash), topics without messages included.
    pub messages: BTreeMap<String, u64>,
    /// The schema name of each topic (without the slash).
    pub schemas: BTreeMap<String, String>,
    /// Every metadata record: its name -> its key-value map.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// The earliest message log time, ns (0 without messages).
    pub start_ns: u64,
    /// The latest message log time, ns (0 without messages).
    pub end_ns: u64,
    /// How many chunks the data section has.
    pub chunks: u32,
}

impl ReadBack {
    /// The names of the metadata records.
    pub fn metadata_names(&self) -> Vec<&str> {
        self.metadata.keys().map(String::as_str).collect()
    }

    /// The samples the recorder counted as dropped, from the record [`Recording::finish`]
    /// writes; `None` if the file has no such record.
    ///
    /// [`Recording::finish`]: super::Recording::finish
    pub fn dropped(&self) -> Option<u64> {
        self.metadata.get(RECORDING_METADATA)?.get("dropped")?.parse().ok()
    }
}

fn read_file(path: &Path) -> Result<Vec<u8>, RecordError> {
    std::fs::read(path).map_err(|source| RecordError::Io {
        path: path.to_path_buf(),
        what: "cannot read the recording",
        source,
    })
}

/// An error of the `mcap` library about `path`.
fn mcap_error(path: &Path, what: impl Into<String>) -> impl FnOnce(mcap::McapError) -> RecordError {
    let (path, what) = (path.to_path_buf(), what.into());
    move |source| RecordError::Mcap { path, what, source }
}

/// Reads the summary section of a finished recording (an error if it has none, e.g. the
/// recorder was killed): per-topic message counts, schema names and the metadata records. Only
/// the file's end is read.
pub fn read_summary(path: &Path) -> Result<ReadBack, RecordError> {
    let summary =
        super::segment::summary(path)?.ok_or_else(|| RecordError::Unfinished { path: path.to_path_buf() })?;
    let stats =
        summary.stats.as_ref().ok_or_else(|| RecordError::NoStatistics { path: path.to_path_buf() })?;
    let mut messages = BTreeMap::new();
    let mut schemas = BTreeMap::new();
    for (id, channel) in &summary.channels {
        let topic = channel.topic.strip_prefix('/').unwrap_or(&channel.topic).to_string();
        let count = stats.channel_message_counts.get(id).copied().unwrap_or(0);
        *messages.entry(topic.clone()).or_insert(0) += count;
        let schema = channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
        schemas.insert(topic, schema);
    }
    let mut metadata = BTreeMap::new();
    let mut file =
        std::fs::File::open(path).map_err(|e| RecordError::io(path, "cannot read the recording", e))?;
    for index in &summary.metadata_indexes {
        let record = super::segment::metadata_at(path, &mut file, index)?;
        metadata.insert(record.name, record.metadata);
    }
    Ok(ReadBack {
        path: path.display().to_string(),
        messages,
        schemas,
        metadata,
        start_ns: stats.message_start_time,
        end_ns: stats.message_end_time,
        chunks: stats.chunk_count,
    })
}

/// One recorded message, decoded.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedMessage {
    /// When the recorder received the sample, ns.
    pub log_time: u64,
    /// When the sample was published (its `t_pub_ns`), ns.
    pub publish_time: u64,
    /// The MCAP sequence (the sample's `seq`, truncated to 32 bits).
    pub sequence: u32,
    /// The flattened values, in encoding order.
    pub values: Vec<Value>,
    /// The length of each of its sequences (one per joint: see [`MessageDefinition::position`]).
    pub lens: Vec<u32>,
}

/// Every message of one topic, decoded by the topic's `ros2msg` definition.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicData {
    /// The topic, without the slash.
    pub topic: String,
    /// The schema name, e.g. `acrl_msgs/msg/JointState`.
    pub schema_name: String,
    /// The parsed definition.
    pub definition: MessageDefinition,
    /// The messages in file order.
    pub messages: Vec<RecordedMessage>,
    /// False if the file had no summary section and reading stopped at its damaged end (an
    /// unfinished chunk of a killed recorder): the messages are those before it.
    pub complete: bool,
}

impl RecordedMessage {
    /// The value of the flattened field `field` (`seq`, `theta[0]`), by `definition`.
    pub fn get(&self, definition: &MessageDefinition, field: &str) -> Option<&Value> {
        self.values.get(definition.position(field, &self.lens)?)
    }
}

impl TopicData {
    /// The flattened field names of message `i` (`seq`, `theta[0]`, `raw[0]`, ...).
    pub fn fields(&self, i: usize) -> Vec<String> {
        self.messages.get(i).map_or_else(Vec::new, |m| self.definition.field_names(&m.lens))
    }

    /// The value of `field` in message `i`.
    pub fn value(&self, i: usize, field: &str) -> Option<&Value> {
        self.messages.get(i)?.get(&self.definition, field)
    }

    /// One number per message for a numeric field (see [`Value::as_f64`]); `None` if a
    /// message has no such field or it is text.
    pub fn column(&self, field: &str) -> Option<Vec<f64>> {
        self.messages.iter().map(|m| m.get(&self.definition, field)?.as_f64()).collect()
    }

    /// One exact integer per message for an unsigned field such as `seq` or `t_origin_ns`.
    pub fn column_u64(&self, field: &str) -> Option<Vec<u64>> {
        self.messages.iter().map(|m| m.get(&self.definition, field)?.as_u64()).collect()
    }

    /// Message `i` as a map of field name -> number (text fields left out).
    pub fn row(&self, i: usize) -> Option<BTreeMap<String, f64>> {
        let m = self.messages.get(i)?;
        let names = self.definition.field_names(&m.lens);
        Some(names.into_iter().zip(&m.values).filter_map(|(n, v)| Some((n, v.as_f64()?))).collect())
    }
}

/// Reads and decodes every message of one topic (given without the slash).
pub fn read_topic(path: &Path, topic: &str) -> Result<TopicData, RecordError> {
    let mut all = read_topics(path, &[topic])?;
    let name = topic.strip_prefix('/').unwrap_or(topic);
    all.remove(name).ok_or_else(|| RecordError::NoTopic { path: path.to_path_buf(), topic: name.into() })
}

/// Reads and decodes every message of the topics given (without the slash) in one pass,
/// keyed by topic. A finished file must be intact; an unfinished one (no summary section) is
/// read up to its damaged end, with [`TopicData::complete`] false. A topic with no channel in
/// the file is an error.
pub fn read_topics(path: &Path, topics: &[&str]) -> Result<BTreeMap<String, TopicData>, RecordError> {
    let out = read_present(path, topics)?;
    for name in topics.iter().map(|t| t.strip_prefix('/').unwrap_or(t)) {
        if !out.contains_key(name) {
            return Err(RecordError::NoTopic { path: path.to_path_buf(), topic: name.to_string() });
        }
    }
    Ok(out)
}

/// [`read_topics`] of the topics the file has a channel of; the others are left out.
pub(crate) fn read_present(path: &Path, topics: &[&str]) -> Result<BTreeMap<String, TopicData>, RecordError> {
    let buf = read_file(path)?;
    let summary = mcap::Summary::read(&buf).ok().flatten();
    let complete = summary.is_some();
    let wanted: Vec<&str> = topics.iter().map(|t| t.strip_prefix('/').unwrap_or(t)).collect();
    let mut out: BTreeMap<String, TopicData> = BTreeMap::new();
    // Channel id -> topic, for the channels of wanted topics.
    let mut channels: BTreeMap<u16, String> = BTreeMap::new();
    let mut tables = Tables {
        path: path.to_path_buf(),
        wanted: &wanted,
        complete,
        out: &mut out,
        channels: &mut channels,
    };
    if let Some(summary) = &summary {
        for channel in summary.channels.values() {
            tables.add_channel(channel)?;
        }
    }
    let options = if complete { Default::default() } else { mcap::read::Options::IgnoreEndMagic.into() };
    let stream = mcap::MessageStream::new_with_options(&buf, options)
        .map_err(mcap_error(path, "cannot read the recording"))?;
    let mut seen: BTreeMap<u16, bool> = BTreeMap::new();
    let mut truncated = false;
    for message in stream {
        let message = match message {
            Ok(m) => m,
            Err(e) if complete => return Err(mcap_error(path, "cannot read the recording")(e)),
            Err(_) => {
                truncated = true;
                break;
            }
        };
        let id = message.channel.id;
        let known = match seen.get(&id) {
            Some(&known) => known,
            None => {
                let known = tables.channels.contains_key(&id) || tables.add_channel(&message.channel)?;
                seen.insert(id, known);
                known
            }
        };
        if !known {
            continue;
        }
        let data = tables.out.get_mut(&tables.channels[&id]).expect("every known channel has its topic");
        let decoded = data.definition.decode(&message.data).map_err(|source| RecordError::Decode {
            path: path.to_path_buf(),
            topic: data.topic.clone(),
            index: data.messages.len(),
            seq: message.sequence,
            source,
        })?;
        data.messages.push(RecordedMessage {
            log_time: message.log_time,
            publish_time: message.publish_time,
            sequence: message.sequence,
            values: decoded.values,
            lens: decoded.lens,
        });
    }
    for data in out.values_mut() {
        data.complete = complete && !truncated;
    }
    Ok(out)
}

/// The topics being read and the channels that carry them.
struct Tables<'a> {
    /// The file, for errors.
    path: PathBuf,
    wanted: &'a [&'a str],
    complete: bool,
    out: &'a mut BTreeMap<String, TopicData>,
    channels: &'a mut BTreeMap<u16, String>,
}

impl Tables<'_> {
    /// Takes note of a channel; true if it carries a wanted topic (whose schema it checks).
    fn add_channel(&mut self, channel: &mcap::Channel) -> Result<bool, RecordError> {
        let name = channel.topic.strip_prefix('/').unwrap_or(&channel.topic);
        if !self.wanted.contains(&name) {
            return Ok(false);
        }
        let refused =
            |why: String| RecordError::Channel { path: self.path.clone(), topic: name.to_string(), why };
        let schema = channel.schema.as_ref().ok_or_else(|| refused("no schema".into()))?;
        if channel.message_encoding != "cdr" || schema.encoding != "ros2msg" {
            return Err(refused(format!(
                "`{}` with a `{}` schema, not cdr with ros2msg",
                channel.message_encoding, schema.encoding
            )));
        }
        let text = std::str::from_utf8(&schema.data)
            .map_err(|e| refused(format!("schema {} is not text: {e}", schema.name)))?;
        let definition =
            MessageDefinition::parse(text).map_err(|e| refused(format!("schema {}: {e}", schema.name)))?;
        if let Some(held) = self.out.get(name) {
            if held.schema_name != schema.name || held.definition != definition {
                return Err(refused("channels of different schemas".into()));
            }
        } else {
            let data = TopicData {
                topic: name.to_string(),
                schema_name: schema.name.clone(),
                definition,
                messages: Vec::new(),
                complete: self.complete,
            };
            self.out.insert(name.to_string(), data);
        }
        self.channels.insert(channel.id, name.to_string());
        Ok(true)
    }
}
