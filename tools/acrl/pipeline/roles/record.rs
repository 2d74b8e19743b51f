//! The `record` role: subscribes to every data topic of the run (and to the roles' status, so
//! restarts are in the recording) and writes each sample into its segment of the run's
//! recording (`recording.mcap`, then `recording-<generation>.mcap`), which Foxglove opens. It
//! never drops a sample on its own (publishers wait for it when it falls behind); a gap in a
//! topic's sequence numbers is written into the recording and counted.
//!
//! It closes a chunk at least every [`FLUSH_EVERY_NS`] and, in lockstep, every half of
//! `pace::record_window` ticks, and then tells the arm how far the recording is durable
//! ([`Recorded`]). A restarted recorder first finishes the segments of the recorders before it
//! (their last complete chunk kept, see [`crate::record::segment`]) and goes on from what they
//! hold: what its predecessor had not made durable reaches it again from the publishers'
//! history, and each sample is in exactly one segment.
//!
//! Beside the project's own topics it writes the standard ones ([`crate::record::standard`]):
//! the joint as `/joint_states`, each role's health as `/diagnostics`, and every line of the
//! roles' logs as `/rosout` ([`crate::pipeline::logtail`]). With `record.live` it
//! also serves every channel to Foxglove as it writes it ([`crate::pipeline::live`]).

use crate::logging::{Level, parse_line};
use crate::pipeline::ipc::Reader;
use crate::pipeline::live::Live;
use crate::pipeline::logtail::LogTail;
use crate::pipeline::pace;
use crate::pipeline::results::{RecordResults, SegmentReport};
use crate::pipeline::runtime::reader::{Ending, Next, ReaderRole, Turn};
use crate::pipeline::runtime::{RoleError, Session};
use crate::record::health::Health;
use crate::record::segment::{self, Finished, Segment};
use crate::record::standard::{
    DIAGNOSTIC_ARRAY_ROS2MSG, DIAGNOSTIC_ARRAY_SCHEMA, DIAGNOSTICS_TOPIC, JOINT_STATE_ROS2MSG,
    JOINT_STATE_SCHEMA, JOINT_STATES_TOPIC, LOG_ROS2MSG, LOG_SCHEMA, LogMessage, ROSOUT_TOPIC,
    encode_diagnostics, encode_joint_state, encode_log,
};
use crate::record::writer::SEGMENT_CHUNKS;
use crate::record::{RecordError, Recordable, Recording, TopicFacts, TopicId};
use acrl_shared::clock::{monotonic_of, now_ns, wall_time_of};
use acrl_shared::messages::{
    Action, EmgSample, Features, Header, HumanFeedback, JointState, Recorded, Reward, RoleStatus, Stamped,
};
use acrl_shared::services::Topic;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Debug;
use std::path::Path;

/// The file in the run folder that holds the live view's address, `ws://HOST:PORT`.
pub const LIVE_URL_FILE: &str = "live.url";

/// How often the roles' logs are looked at for new lines.
const LOG_POLL_EVERY_NS: u64 = 250_000_000;

/// How often `/diagnostics` repeats the roles' health when nothing changes.
const DIAGNOSTICS_EVERY_NS: u64 = 1_000_000_000;

/// How long a recorder on a full disk waits for the lockstep loop to reach its window's edge
/// before it finishes its segment anyway.
const FULL_DISK_GRACE_NS: u64 = 1_000_000_000;

/// A chunk is closed at least this often (while it holds anything): what a chunk holds is
/// lost only if every process of the run dies before it is closed.
pub const FLUSH_EVERY_NS: u64 = 250_000_000;
/// How long a recorder asked to stop waits, at most, for the arm's end mark: every role is
/// asked at once (Ctrl-C, or the supervisor's death), and the arm sends its end mark after it
/// has stopped, so a recorder that left at once could close its segment without it.
const END_MARK_GRACE: std::time::Duration = std::time::Duration::from_secs(2);

/// What a restarted recorder cannot learn from the segments: how far each role's log has been
/// copied to `/rosout`, as of the last chunk closed (a kill before the next save copies a few
/// lines twice, never loses one).
#[derive(Default, Serialize, Deserialize)]
pub(super) struct RecordState {
    log_offsets: BTreeMap<String, u64>,
}

/// The roles' log lines on their way to `/rosout`.
struct Rosout {
    tail: LogTail,
    topic: TopicId,
    written: u32,
    polled_ns: u64,
}

impl Rosout {
    fn open(ctx: &Session, rec: &mut Recording, st: &RecordState) -> Result<Self, RecordError> {
        Ok(Self {
            tail: LogTail::new(&ctx.dir.join("logs"), &st.log_offsets),
            topic: rec.add_schema_topic(ROSOUT_TOPIC, LOG_SCHEMA, LOG_ROS2MSG)?,
            written: 0,
            polled_ns: 0,
        })
    }

    /// Copies the lines written since the last time, at most every [`LOG_POLL_EVERY_NS`]
    /// unless `now`; returns whether it looked. A line that is not a log line (a program of
    /// the user's printing, a traceback) is copied as an info line of its file's role,
    /// stamped when it was read.
    fn copy(&mut self, rec: &mut Recording, now: bool) -> Result<bool, RecordError> {
        let t = now_ns();
        if !now && t.saturating_sub(self.polled_ns) < LOG_POLL_EVERY_NS {
            return Ok(false);
        }
        self.polled_ns = t;
        let topic = self.topic;
        let mut failed = None;
        let written = &mut self.written;
        self.tail.poll(|file, text| {
            let parsed = parse_line(text);
            // A line's stamp is the wall clock's; the recording's log times, the monotonic one's.
            let (stamp_ns, level, name, msg, log_time) = match &parsed {
                Some(l) => {
                    let wall = std::time::UNIX_EPOCH + std::time::Duration::from_nanos(l.stamp_ns);
                    (l.stamp_ns, l.level, l.name.as_str(), l.message.as_str(), monotonic_of(wall))
                }
                None => {
                    let wall = wall_time_of(t).duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
                    (wall.as_nanos() as u64, Level::Info, file, text, t)
                }
            };
            let log =
                LogMessage { stamp_ns, level: level.rosout(), name, msg, file: "", function: "", line: 0 };
            let done = rec.write_encoded(topic, *written, log_time, log_time, |out| encode_log(out, &log));
            *written += 1;
            if let Err(e) = done {
                failed.get_or_insert(e);
            }
        });
        failed.map_or(Ok(true), Err)
    }
}

/// One subscribed topic and its channel in the recording.
struct Tap<T: Recordable + Stamped + Debug + ZeroCopySend + 'static> {
    reader: Reader<T>,
    topic: TopicId,
    /// The newest `(generation, seq)` of a data sample in this or an earlier segment (a cell:
    /// the WaitSet holds a borrow of the inbox).
    last: std::cell::Cell<Option<(u32, u64)>>,
    /// The `seq` of the end mark written, in this or an earlier segment.
    end: std::cell::Cell<Option<u64>>,
}

impl<T: Recordable + Stamped + Debug + ZeroCopySend + 'static> Tap<T> {
    /// Subscribes to `topic` (with the whole history: what a dead recorder had not made
    /// durable) and goes on from where the earlier segments stop.
    fn open(ctx: &Session, rec: &mut Recording, topic: Topic, earlier: &Earlier) -> Result<Self, RoleError> {
        let reader = ctx.ipc.recorder_reader::<T>(topic)?;
        let name = topic.name();
        let id = rec.add_topic::<T>(name)?;
        let held = earlier.topics.get(name).copied().unwrap_or_default();
        if let Some((_, seq)) = held.last {
            rec.expect_seq(id, seq + 1)?;
        }
        Ok(Self {
            reader,
            topic: id,
            last: std::cell::Cell::new(held.last),
            end: std::cell::Cell::new(held.end_seq),
        })
    }

    /// Writes every pending sample that carries data (not the warm-up round's, not the end
    /// marks other than the joint state's, which holds the final angle, and not what this or
    /// an earlier segment already holds); returns how many were written. Calls `on` for each
    /// sample received and `written` for each one written.
    fn drain(
        &self,
        rec: &mut Recording,
        keep_end: bool,
        mut on: impl FnMut(&T),
        mut written: impl FnMut(&mut Recording, &T) -> Result<(), RecordError>,
    ) -> Result<u64, RoleError> {
        let mut n = 0;
        while let Some(sample) = self.reader.receive()? {
            on(&sample);
            let h = Recordable::header(&sample);
            let at = (Stamped::generation(&sample), h.seq);
            if h.is_warmup() {
                continue;
            }
            if h.is_end() {
                if !keep_end || self.end.get() == Some(h.seq) {
                    continue;
                }
                self.end.set(Some(h.seq));
            } else {
                if self.last.get().is_some_and(|l| at <= l) {
                    continue;
                }
                if self.last.get().is_some_and(|(g, _)| at.0 > g) {
                    // A newer process numbers its messages afresh: no gap to count at the change.
                    rec.restart_seq(self.topic)?;
                }
                self.last.set(Some(at));
            }
            rec.write(self.topic, &sample, now_ns())?;
            written(rec, &sample)?;
            n += 1;
        }
        Ok(n)
    }

    /// [`Self::drain`] of a topic whose end mark carries nothing and that nothing else mirrors.
    fn drain_data(&self, rec: &mut Recording) -> Result<u64, RoleError> {
        self.drain(rec, false, |_| {}, |_, _| Ok(()))
    }
}

/// Every recorded topic.
struct Taps {
    joints: Tap<JointState>,
    emg: Tap<EmgSample>,
    features: Tap<Features>,
    rewards: Tap<Reward>,
    actions: Tap<Action>,
    feedback: Tap<HumanFeedback>,
    status: Reader<RoleStatus>,
    status_topic: TopicId,
    /// The standard topics: the joints and the roles' health.
    joint_states: TopicId,
    joint_names: Vec<String>,
    diagnostics: TopicId,
}

impl Taps {
    /// Writes everything pending; sets `ended` when the joint state closes the run.
    fn drain_all(
        &self,
        rec: &mut Recording,
        health: &mut Health,
        ended: &mut bool,
    ) -> Result<u64, RoleError> {
        let names = self.joint_names.as_slice();
        let joint_states = |rec: &mut Recording, js: &JointState| {
            let h = &js.header;
            let n = (js.joints as usize).min(names.len());
            rec.write_encoded(self.joint_states, h.seq as u32, now_ns(), h.t_pub_ns, |out| {
                encode_joint_state(out, h.t_origin_ns, &names[..n], &js.theta[..n], &js.velocity[..n])
            })?;
            Ok(())
        };
        let mut n = self.joints.drain(rec, true, |js| *ended |= js.header.is_end(), joint_states)?;
        n += self.emg.drain_data(rec)?;
        n += self.features.drain_data(rec)?;
        n += self.rewards.drain_data(rec)?;
        n += self.actions.drain_data(rec)?;
        n += self.feedback.drain_data(rec)?;
        while let Some(s) = self.status.receive()? {
            let now = now_ns();
            rec.write_unsequenced(self.status_topic, &s, now)?;
            // On every change of a role's state, and at most once a second otherwise.
            if health.update(&s) || now.saturating_sub(health.published_ns) >= DIAGNOSTICS_EVERY_NS {
                health.published_ns = now;
                let seq = health.published;
                health.published += 1;
                rec.write_encoded(self.diagnostics, seq, now, now, |out| {
                    encode_diagnostics(out, now, &health.statuses())
                })?;
            }
        }
        Ok(n)
    }

    /// The last tick whose joint state is written (end marks aside).
    fn last_tick(&self) -> Option<u64> {
        self.joints.last.get().map(|(_, seq)| seq)
    }
}

/// Where the segments written before this recorder's stop: what each topic holds last.
#[derive(Default)]
struct Earlier {
    topics: BTreeMap<String, TopicFacts>,
}

impl Earlier {
    /// Finishes every segment of run folder `dir` whose writer died (a recorder killed, every
    /// process of an earlier run killed at once) and reads what they hold: per topic, its
    /// newest data sample and the last end mark, of the newest segment that has them.
    fn finish_and_read(dir: &Path) -> Result<Self, RoleError> {
        segment::remove_unfinished_recoveries(dir);
        let mut held = Self::default();
        for path in segment::segments(dir) {
            match segment::finish(&path)? {
                Finished::Whole => {}
                Finished::Recovered(r) => tracing::info!(
                    "finished {}: {} complete chunks ({} messages) kept, {} bytes of an unfinished chunk left out",
                    path.display(),
                    r.chunks,
                    r.messages,
                    r.lost_bytes
                ),
                Finished::Empty => {
                    tracing::info!("removed {}: its recorder died before it wrote anything", path.display());
                    continue;
                }
            }
            let Segment { facts, .. } = segment::read_segment(&path)?;
            for (name, t) in facts.topics {
                let held = held.topics.entry(name).or_default();
                if t.last.is_some() {
                    held.last = t.last;
                }
                if t.end_seq.is_some() {
                    held.end_seq = t.end_seq;
                }
            }
        }
        Ok(held)
    }

    /// The earlier segments' last tick: the first whose samples may not all be on the disk.
    fn durable(&self) -> u64 {
        self.topics.get(Topic::JointState.name()).and_then(|t| t.last).map_or(0, |(_, seq)| seq)
    }
}

/// When the open chunk is closed, and what the arm is told then.
struct Durability {
    out: std::rc::Rc<crate::pipeline::ipc::Outbox<Recorded>>,
    flushed_ns: u64,
    /// The last tick written when the chunk was last closed.
    flushed_tick: Option<u64>,
    /// The lockstep arm's window (`pace::record_window`): a chunk is closed every half of it.
    window: Option<u64>,
    /// The first tick not durable, as last told.
    told: u64,
}

impl Durability {
    /// Whether the open chunk is due to be closed.
    fn due(&self, rec: &Recording, tick: Option<u64>, now: u64) -> bool {
        let ticks = match (tick, self.flushed_tick) {
            (Some(t), Some(f)) => t.saturating_sub(f),
            (Some(t), None) => t,
            _ => 0,
        };
        rec.unflushed_bytes() > 0
            && (now.saturating_sub(self.flushed_ns) >= FLUSH_EVERY_NS
                || self.window.is_some_and(|window| ticks >= window / 2))
    }

    /// Closes the chunk and tells the arm that the ticks before `tick` are durable: all their
    /// samples were published before tick `tick`'s joint state, and taken with it or before.
    /// Once the disk is full the arm is told nothing more: it stops at its window's edge.
    fn flush(&mut self, rec: &mut Recording, tick: Option<u64>, now: u64) -> Result<(), RoleError> {
        rec.flush()?;
        self.flushed_ns = now;
        self.flushed_tick = tick;
        if let Some(t) = tick
            && rec.out_of_room().is_none()
        {
            self.tell(t)?;
        }
        Ok(())
    }

    /// Tells the arm that every sample of the ticks before `tick` is on the disk.
    fn tell(&mut self, tick: u64) -> Result<(), RoleError> {
        let now = now_ns();
        self.told = self.told.max(tick);
        Ok(self.out.send(Recorded { header: Header::new(tick, now, now) })?)
    }

    /// Whether the recording holds everything the loop can send before it waits: in lockstep
    /// the arm's last tick before its window's edge, in realtime whatever came so far.
    fn caught_up(&self, last_tick: Option<u64>) -> bool {
        match self.window {
            Some(window) => last_tick.is_some_and(|t| t + 1 >= self.told.saturating_add(window)),
            None => true,
        }
    }
}

/// The file `rec` is writing, in the summary's terms, once finished by its writer.
fn segment_report(rec: &Recording, joints: TopicId) -> SegmentReport {
    let s = rec.summary();
    let ticks = rec.topic_facts(joints).unwrap_or_default();
    SegmentReport {
        path: s.path,
        first_tick: ticks.first.map(|k| k.1),
        last_tick: ticks.last.map(|k| k.1),
        messages: s.messages.values().sum(),
        dropped: s.dropped,
        complete: true,
    }
}

/// The recorder at work: its open segment and everything it reads.
pub(super) struct Recorder {
    rec: Recording,
    taps: Taps,
    health: Health,
    rosout: Rosout,
    durability: Durability,
    /// The open segment's path, and the parts rolled over from it so far.
    path: std::path::PathBuf,
    generation: u32,
    parts: u32,
    finished: Vec<SegmentReport>,
    /// The arm's end mark is written.
    ended: bool,
    /// The messages written.
    written: u64,
    /// Once the disk is full: since when. The recorder takes what the loop still sends, into
    /// the room its recording allocated ahead, finishes its segment and stops the run.
    full_since: Option<u64>,
}

impl Recorder {
    /// Finishes the segments of the recorders before it, opens its own and subscribes to
    /// every topic, going on from what the earlier segments hold.
    pub(super) fn open(ctx: &Session, st: &RecordState) -> Result<Self, RoleError> {
        let earlier = Earlier::finish_and_read(&ctx.dir)?;
        let path = segment::segment_path(&ctx.dir, ctx.generation);
        let mut run = BTreeMap::new();
        run.insert("mode".to_string(), ctx.cfg.run.mode.name().to_string());
        run.insert("reward".to_string(), ctx.cfg.run.reward.name().to_string());
        run.insert("human".to_string(), ctx.cfg.run.human.name().to_string());
        run.insert("seed".to_string(), ctx.cfg.run.seed.to_string());
        run.insert("steps".to_string(), ctx.cfg.run.steps.to_string());
        run.insert("generation".to_string(), ctx.generation.to_string());
        let mut rec = Recording::create_with(&path, &ctx.cfg.to_toml(), &run, ctx.cfg.record.compression)?;
        if let Some(addr) = ctx.cfg.record.live {
            let live = Live::start(addr, ctx.ipc.run())?;
            // The address actually served (port 0 asks for any free one), for the viewer to read.
            let url = ctx.dir.join(LIVE_URL_FILE);
            acrl_shared::storage::write_atomic(&url, format!("{}\n", live.url()).as_bytes())
                .map_err(|e| RecordError::io(&url, "cannot write", e))?;
            rec.mirror_to(Box::new(live));
        }
        let taps = Taps {
            joints: Tap::open(ctx, &mut rec, Topic::JointState, &earlier)?,
            emg: Tap::open(ctx, &mut rec, Topic::Emg, &earlier)?,
            features: Tap::open(ctx, &mut rec, Topic::Features, &earlier)?,
            rewards: Tap::open(ctx, &mut rec, Topic::Reward, &earlier)?,
            actions: Tap::open(ctx, &mut rec, Topic::Action, &earlier)?,
            feedback: Tap::open(ctx, &mut rec, Topic::Feedback, &earlier)?,
            // Status messages come from many processes, each counting on its own: no gap counting.
            status: ctx.ipc.reader::<RoleStatus>(Topic::Status, 256)?,
            status_topic: rec.add_topic::<RoleStatus>(Topic::Status.name())?,
            joint_states: rec.add_schema_topic(
                JOINT_STATES_TOPIC,
                JOINT_STATE_SCHEMA,
                JOINT_STATE_ROS2MSG,
            )?,
            joint_names: ctx.cfg.joints().iter().map(|j| j.name.clone()).collect(),
            diagnostics: rec.add_schema_topic(
                DIAGNOSTICS_TOPIC,
                DIAGNOSTIC_ARRAY_SCHEMA,
                DIAGNOSTIC_ARRAY_ROS2MSG,
            )?,
        };
        let rosout = Rosout::open(ctx, &mut rec, st)?;
        let lockstep = ctx.cfg.run.mode == acrl_shared::Mode::Lockstep;
        let mut durability = Durability {
            out: ctx.outbox::<Recorded>(Topic::Recorded)?,
            flushed_ns: now_ns(),
            flushed_tick: taps.last_tick(),
            window: lockstep.then(|| pace::record_window(&ctx.cfg)),
            told: 0,
        };
        // What the earlier segments hold is durable: a restarted arm reads it from the history.
        // (Of their last tick, the dead writer may not have closed every sample: those are
        // still in the publishers' history, half of which is a margin.)
        durability.tell(earlier.durable())?;
        Ok(Self {
            rec,
            taps,
            health: Health::default(),
            rosout,
            durability,
            path,
            generation: ctx.generation,
            parts: 0,
            finished: Vec::new(),
            ended: false,
            written: 0,
            full_since: None,
        })
    }

    fn drain_all(&mut self) -> Result<u64, RoleError> {
        self.taps.drain_all(&mut self.rec, &mut self.health, &mut self.ended)
    }
}

/// Woken by the arm every many ticks (see `pace`), it takes everything pending on every topic;
/// it listens to no other topic, so their publishers have no wake-up to send it. It also wakes
/// every [`FLUSH_EVERY_NS`], to close its chunk and to take what publishers hand a new recorder
/// as history while the loop waits for it. (It must also receive while the publishers are still
/// sending: iceoryx2 0.10 does not hand a subscriber the samples of a publisher that stopped
/// sending before the subscriber's first receive.)
impl ReaderRole for Recorder {
    type State = RecordState;
    type Results = RecordResults;

    const WOKEN_BY: Topic = Topic::RecordTicks;
    const EVERY: std::time::Duration = std::time::Duration::from_nanos(FLUSH_EVERY_NS);

    fn woken(&mut self, st: &mut RecordState, stop: bool) -> Result<Turn, RoleError> {
        let mut turn = Turn::default();
        let n = self.drain_all()?;
        self.rosout.copy(&mut self.rec, false)?;
        self.written += n;
        let now = now_ns();
        let last_tick = self.taps.last_tick();
        if self.durability.due(&self.rec, last_tick, now) {
            self.durability.flush(&mut self.rec, last_tick, now)?;
            // The offsets as of the chunk just closed: a kill before the next copies a few
            // lines again rather than losing them.
            st.log_offsets = self.rosout.tail.offsets();
            turn.save = Some(last_tick.unwrap_or(0));
            if self.rec.chunks() >= SEGMENT_CHUNKS && self.rec.out_of_room().is_none() {
                self.parts += 1;
                let report = segment_report(&self.rec, self.taps.joints.topic);
                self.rec.roll(&segment::part_path(&self.path, self.generation, self.parts))?;
                self.finished.push(report);
            }
        }
        if let Some(full) = self.rec.out_of_room() {
            let since = *self.full_since.get_or_insert(now);
            if self.durability.caught_up(last_tick) || now.saturating_sub(since) >= FULL_DISK_GRACE_NS {
                tracing::error!("{full}: finishing the recording, then the run stops");
                turn.next = Next::Stop;
                return Ok(turn);
            }
        }
        turn.progressed = n > 0;
        if self.ended || stop {
            turn.next = Next::Close;
        }
        Ok(turn)
    }

    fn closing(
        &mut self,
        _st: &mut RecordState,
        wait: &mut dyn FnMut(std::time::Duration),
    ) -> Result<(), RoleError> {
        // Whatever was published before the end is in the queues: take it all.
        self.written += self.drain_all()?;
        let asked = std::time::Instant::now();
        while !self.ended && asked.elapsed() < END_MARK_GRACE {
            wait(Self::EVERY / 10);
            self.written += self.drain_all()?;
        }
        self.rosout.copy(&mut self.rec, true)?;
        Ok(())
    }

    fn finish(mut self, st: &mut RecordState) -> Result<Ending<RecordResults>, RoleError> {
        self.finished.push(segment_report(&self.rec, self.taps.joints.topic));
        let full = self.rec.out_of_room().cloned();
        self.rec.finish()?;
        st.log_offsets = self.rosout.tail.offsets();
        Ok(Ending {
            count: self.written,
            save: self.taps.last_tick().unwrap_or(0),
            results: RecordResults { segments: self.finished },
            hops: Vec::new(),
            // The segment is finished; the run must stop (the results may not fit any more).
            then: full.map(RoleError::NoSpace),
        })
    }
}
