//! The `record` role: subscribes to every data topic of the run (and to the roles' status, so
//! restarts are in the recording) and writes each sample into `recording.mcap`, which
//! Foxglove opens. It never drops a sample on its own (publishers wait for it when it falls
//! behind); a gap in a topic's sequence numbers is counted. A restarted recorder writes a new
//! segment, `recording-<generation>.mcap`, and counts what it missed while it was down.
//!
//! Beside the project's own topics it writes the standard ones ([`crate::record::standard`]):
//! the joint as `/joint_states`, each role's health as `/diagnostics`, and every line of the
//! roles' logs as `/rosout` ([`crate::pipeline::logtail`]). With `record.live` it
//! also serves every channel to Foxglove as it writes it ([`crate::pipeline::live`]).

use crate::logging::{Level, parse_line};
use crate::pipeline::ipc::{RECORDER_BUFFER, Reader};
use crate::pipeline::live::Live;
use crate::pipeline::logtail::LogTail;
use crate::pipeline::results::{RecordResults, RecordingReport};
use crate::pipeline::runtime::Session;
use crate::pipeline::runtime::state::Persist;
use crate::pipeline::runtime::wait::{wait_attached, waitset};
use crate::record::health::Health;
use crate::record::standard::{
    DIAGNOSTIC_ARRAY_ROS2MSG, DIAGNOSTIC_ARRAY_SCHEMA, DIAGNOSTICS_TOPIC, JOINT_STATE_ROS2MSG,
    JOINT_STATE_SCHEMA, JOINT_STATES_TOPIC, LOG_ROS2MSG, LOG_SCHEMA, LogMessage, ROSOUT_TOPIC,
    encode_diagnostics, encode_joint_state, encode_log,
};
use crate::record::{Recordable, Recording, TopicId};
use acrl_shared::clock::{monotonic_of, now_ns, wall_time_of};
use acrl_shared::messages::{
    Action, EmgSample, Features, HumanFeedback, JointState, Reward, RoleStatus, Stamped,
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

/// Flush the file after this many samples, so a crash loses little.
const FLUSH_EVERY: u64 = 50_000;

/// The newest `(generation, seq)` written per topic: a restarted recorder counts the gap after
/// it.
#[derive(Default, Serialize, Deserialize)]
struct RecordState {
    last_seq: BTreeMap<String, (u32, u64)>,
    /// The recording files written so far, oldest first.
    segments: Vec<String>,
    /// How far each role's log has been copied to `/rosout`.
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
    fn open(ctx: &Session, rec: &mut Recording, st: &RecordState) -> Result<Self, String> {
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
    fn copy(&mut self, rec: &mut Recording, now: bool) -> Result<bool, String> {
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
                failed.get_or_insert(e.to_string());
            }
        });
        failed.map_or(Ok(true), Err)
    }
}

/// One subscribed topic and its channel in the recording.
struct Tap<T: Recordable + Stamped + Debug + ZeroCopySend + 'static> {
    reader: Reader<T>,
    topic: TopicId,
    name: &'static str,
    /// The newest `(generation, seq)` written (a cell: the WaitSet holds a borrow of the
    /// inbox).
    last: std::cell::Cell<Option<(u32, u64)>>,
}

impl<T: Recordable + Stamped + Debug + ZeroCopySend + 'static> Tap<T> {
    fn open(ctx: &Session, rec: &mut Recording, topic: Topic, st: &RecordState) -> Result<Self, String> {
        let reader = ctx.ipc.reader::<T>(topic, RECORDER_BUFFER)?;
        let name = topic.name();
        let id = rec.add_topic::<T>(name)?;
        let last = st.last_seq.get(name).copied();
        if let Some((_, seq)) = last {
            rec.expect_seq(id, seq + 1)?;
        }
        Ok(Self { reader, topic: id, name, last: std::cell::Cell::new(last) })
    }

    /// Writes every pending sample that carries data (not the warm-up round's, not the end
    /// marks other than the joint state's, which holds the final angle, and not what an
    /// earlier segment already holds); returns how many were written. Calls `on` for each
    /// sample received and `written` for each one written.
    fn drain(
        &self,
        rec: &mut Recording,
        keep_end: bool,
        mut on: impl FnMut(&T),
        mut written: impl FnMut(&mut Recording, &T) -> Result<(), String>,
    ) -> Result<u64, String> {
        let mut n = 0;
        while let Some(sample) = self.reader.receive()? {
            on(&sample);
            let h = Recordable::header(&sample);
            let at = (Stamped::generation(&sample), h.seq);
            if h.is_warmup() || (h.is_end() && !keep_end) || self.last.get().is_some_and(|l| at <= l) {
                continue;
            }
            if self.last.get().is_some_and(|(g, _)| at.0 > g) {
                // A newer process numbers its messages afresh: no gap to count at the change.
                rec.restart_seq(self.topic)?;
            }
            rec.write(self.topic, &sample, now_ns())?;
            written(rec, &sample)?;
            self.last.set(Some(at));
            n += 1;
        }
        Ok(n)
    }

    /// [`Self::drain`] of a topic whose end mark carries nothing and that nothing else mirrors.
    fn drain_data(&self, rec: &mut Recording) -> Result<u64, String> {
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
    fn drain_all(&self, rec: &mut Recording, health: &mut Health, ended: &mut bool) -> Result<u64, String> {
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

    /// The newest `seq` written per topic.
    fn last_seqs(&self) -> [(&'static str, Option<(u32, u64)>); 6] {
        [
            (self.joints.name, self.joints.last.get()),
            (self.emg.name, self.emg.last.get()),
            (self.features.name, self.features.last.get()),
            (self.rewards.name, self.rewards.last.get()),
            (self.actions.name, self.actions.last.get()),
            (self.feedback.name, self.feedback.last.get()),
        ]
    }
}

/// The recording file of a generation of the recorder.
fn segment(dir: &Path, generation: u32) -> std::path::PathBuf {
    // The run's first recorder writes `recording.mcap` (a resumed run's first one is of a
    // later generation); a restarted one, a segment of its own.
    let first = dir.join("recording.mcap");
    if first.exists() { dir.join(format!("recording-{generation}.mcap")) } else { first }
}

pub fn run(ctx: &mut Session) -> Result<u64, String> {
    let (mut persist, restored) = Persist::open(ctx, &RecordState::default())?;
    let mut st = restored.map_or_else(RecordState::default, |(_, s)| s);
    let path = segment(&ctx.dir, ctx.generation);
    st.segments.push(path.display().to_string());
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
        std::fs::write(ctx.dir.join(LIVE_URL_FILE), format!("{}\n", live.url()))
            .map_err(|e| format!("{}: {e}", ctx.dir.join(LIVE_URL_FILE).display()))?;
        rec.mirror_to(Box::new(live));
    }
    let taps = Taps {
        joints: Tap::open(ctx, &mut rec, Topic::JointState, &st)?,
        emg: Tap::open(ctx, &mut rec, Topic::Emg, &st)?,
        features: Tap::open(ctx, &mut rec, Topic::Features, &st)?,
        rewards: Tap::open(ctx, &mut rec, Topic::Reward, &st)?,
        actions: Tap::open(ctx, &mut rec, Topic::Action, &st)?,
        feedback: Tap::open(ctx, &mut rec, Topic::Feedback, &st)?,
        // Status messages come from many processes, each counting on its own: no gap counting.
        status: ctx.ipc.reader::<RoleStatus>(Topic::Status, 256)?,
        status_topic: rec.add_topic::<RoleStatus>(Topic::Status.name())?,
        joint_states: rec.add_schema_topic(JOINT_STATES_TOPIC, JOINT_STATE_SCHEMA, JOINT_STATE_ROS2MSG)?,
        joint_names: ctx.cfg.joints().iter().map(|j| j.name.clone()).collect(),
        diagnostics: rec.add_schema_topic(
            DIAGNOSTICS_TOPIC,
            DIAGNOSTIC_ARRAY_SCHEMA,
            DIAGNOSTIC_ARRAY_ROS2MSG,
        )?,
    };
    let mut health = Health::default();
    let mut rosout = Rosout::open(ctx, &mut rec, &st)?;
    // Woken by the arm every many ticks (see `pace`), it takes everything pending on every topic;
    // it listens to no other topic, so their publishers have no wake-up to send it.
    // (It must also receive while the publishers are still sending: iceoryx2 0.10 does not
    // hand a subscriber the samples of a publisher that stopped sending before the
    // subscriber's first receive.)
    let refresh = ctx.refresh_listener()?;
    let ws = waitset()?;
    let tick = ctx.ipc.event_listener(Topic::RecordTicks)?;
    let g_joint = ws.attach_notification(&tick).map_err(|e| format!("{e:?}"))?;
    let g_refresh = ws.attach_notification(&refresh).map_err(|e| format!("{e:?}"))?;
    let attached = [(&g_joint, &tick), (&g_refresh, &refresh)];
    ctx.announce(RoleStatus::READY, 0);

    let mut ended = false;
    let mut written = 0u64;
    let mut since_flush = 0u64;
    loop {
        let woken = wait_attached(&ws, &attached, None)?;
        let n = taps.drain_all(&mut rec, &mut health, &mut ended)?;
        if rosout.copy(&mut rec, false)? {
            st.log_offsets = rosout.tail.offsets();
        }
        written += n;
        since_flush += n;
        if since_flush >= FLUSH_EVERY {
            rec.flush()?;
            since_flush = 0;
        }
        if n > 0 || ended {
            for (name, last) in taps.last_seqs() {
                // Updated in place: no allocation once every topic has its entry.
                match (last, st.last_seq.get_mut(name)) {
                    (Some(l), Some(v)) => *v = l,
                    (Some(l), None) => {
                        st.last_seq.insert(name.to_string(), l);
                    }
                    (None, _) => {}
                }
            }
            persist.save(written, &st)?;
            if let Some((_, tick)) = taps.joints.last.get() {
                ctx.progress(tick);
            }
        }
        if ended || woken.stop {
            // Whatever was published before the end is in the queues: take it all.
            written += taps.drain_all(&mut rec, &mut health, &mut ended)?;
            rosout.copy(&mut rec, true)?;
            break;
        }
    }
    let summary = rec.finish()?;
    let recording = RecordingReport {
        path: summary.path,
        messages: summary.messages,
        dropped: summary.dropped,
        segments: st.segments.clone(),
    };
    ctx.write_results(written, &[], RecordResults { recording })?;
    Ok(written)
}
