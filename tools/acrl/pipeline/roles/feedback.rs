//! The `feedback` role with the simulated teacher: it watches each tick's error and sends the
//! presses due on a later tick, then a mark that closes that tick's presses, so the reward of
//! every tick carries exactly the presses due on it, in realtime and in lockstep. No press is
//! due sooner than the teacher's shortest reaction delay (its `lead`, 7 ticks with the paper's
//! parameters) after the tick it saw, so having seen tick `k` it closes tick `k + lead`: the
//! reward of a tick never waits for the teacher's view of the tick before.
//! The teacher's state is saved after every tick; a restarted teacher presses the same keys.

use crate::pipeline::context::{RoleContext, RoleResults, hop_histogram, record_hop, wait_attached, waitset};
use crate::pipeline::ipc::{LOOP_BUFFER, Outbox};
use crate::pipeline::persist::{Persist, Sent};
use acrl_feedback::Teacher;
use acrl_shared::clock::now_ns;
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::{Header, HumanFeedback, JointState, RoleStatus};
use acrl_shared::seeds::{Stream, stream_seed};
use acrl_shared::services::{Role, Topic};
use serde::{Deserialize, Serialize};

/// How many of its last messages a restarted teacher keeps to send again (whole ticks only):
/// the marks of more ticks than it runs ahead of the loop, and more presses than a person
/// gives in them.
const RESEND: usize = 16;

/// All the teacher process must not lose.
#[derive(Serialize, Deserialize)]
struct FeedbackState {
    teacher: Teacher,
    /// The next tick to watch; `None` before the first ticks have been closed.
    next_tick: Option<u64>,
    /// The newest tick closed.
    closed_through: u64,
    /// The next message's sequence number.
    seq: u64,
    presses: u64,
    /// The last messages sent: the marks and presses of the last ticks.
    sent: Sent<HumanFeedback>,
}

impl FeedbackState {
    /// Sends the presses due at `tick`, then the mark that closes it; one wake-up for all.
    fn close(&mut self, out: &Outbox<HumanFeedback>, generation: u32, tick: u64) -> Result<(), String> {
        while let Some(p) = self.teacher.next_due(tick) {
            self.send(out, generation, tick, p.value, HumanFeedback::PRESS)?;
            self.presses += 1;
        }
        self.send(out, generation, tick, 0.0, HumanFeedback::CLOSED)?;
        out.wake();
        Ok(())
    }

    fn send(
        &mut self,
        out: &Outbox<HumanFeedback>,
        generation: u32,
        due_tick: u64,
        value: f64,
        kind: u32,
    ) -> Result<(), String> {
        let now = now_ns();
        let header = Header::new(self.seq, now, now);
        self.seq += 1;
        let source = HumanFeedback::TEACHER;
        let msg = HumanFeedback { header, due_tick, value, kind, source, generation, reserved: 0 };
        self.sent.send_quietly(out, msg)
    }
}

pub fn run(ctx: &mut RoleContext) -> Result<u64, String> {
    let cfg = ctx.cfg.clone();
    let out = ctx.outbox::<HumanFeedback>(Topic::Feedback)?;
    let joints = ctx.ipc.inbox_woken_by::<JointState>(Topic::JointState, Topic::Ticks, LOOP_BUFFER)?;
    let refresh = ctx.refresh_listener()?;
    let ws = waitset()?;
    let g_joint = ws.attach_notification(joints.listener()).map_err(|e| format!("{e:?}"))?;
    let g_refresh = ws.attach_notification(&refresh).map_err(|e| format!("{e:?}"))?;
    let attached = [(&g_joint, joints.listener()), (&g_refresh, &refresh)];
    let fresh = FeedbackState {
        teacher: Teacher::new(&cfg.feedback, cfg.run.rate_hz, stream_seed(cfg.run.seed, Stream::Teacher)),
        next_tick: None,
        closed_through: 0,
        seq: 0,
        presses: 0,
        sent: Sent::new(RESEND),
    };
    let (mut persist, restored) = Persist::open(ctx, &fresh)?;
    let resumed = restored.is_some();
    let mut st = restored.map_or(fresh, |(_, s)| s);
    // After a person at the keyboard: above their presses (see `teacher_sequence`).
    st.seq = st.seq.max(super::keyboard::keyboard_sequence(ctx));
    let mut hop = hop_histogram(Topic::JointState, Role::Feedback);
    ctx.announce(RoleStatus::READY, st.next_tick.unwrap_or(0));
    if resumed {
        // The reward process drops what it holds of the old generation from the first tick
        // it is sent again on: every message of that tick must come.
        st.sent.resend_whole(&out, |m| m.due_tick)?;
    }

    let lead = st.teacher.lead();
    // The teacher runs `lead` ticks ahead of the loop, up to the tick after the last (which
    // the reward's end of run waits for).
    let last = cfg.run.steps;
    if st.next_tick.is_none() {
        // Nothing is due before the teacher's first reaction, but those ticks must be closed.
        for t in 0..lead.min(last + 1) {
            st.close(&out, ctx.generation, t)?;
        }
        st.closed_through = lead.min(last + 1) - 1;
        st.next_tick = Some(0);
        persist.save(0, &st)?;
    }
    loop {
        let woken = wait_attached(&ws, &attached, None)?;
        if woken.fired(1) {
            out.refresh();
        }
        while let Some(js) = joints.receive()? {
            if js.header.is_warmup() {
                continue;
            }
            record_hop(&mut hop, &js.header, now_ns());
            if js.header.is_end() {
                return finish(ctx, &st, hop);
            }
            let k = js.header.seq;
            if st.next_tick.is_some_and(|n| k < n) {
                continue;
            }
            st.teacher.observe(k, js.theta - js.target);
            // One tick a tick, but never a past one (a teacher started in the middle of a
            // run closes from the tick after the one it sees first).
            for t in (st.closed_through + 1).max(k + 1)..=(k + lead).min(last) {
                st.close(&out, ctx.generation, t)?;
                st.closed_through = t;
            }
            st.next_tick = Some(k + 1);
            persist.save(k, &st)?;
            ctx.progress(k);
        }
        if woken.stop {
            return finish(ctx, &st, hop);
        }
    }
}

fn finish(ctx: &RoleContext, st: &FeedbackState, hop: LatencyHistogram) -> Result<u64, String> {
    let ticks = st.next_tick.unwrap_or(0);
    let mut results = RoleResults { ticks, histograms: vec![hop], ..Default::default() };
    results.extra.insert("presses".into(), st.presses.into());
    ctx.write_results(&results)?;
    Ok(ticks)
}

/// The generation of the newest simulated teacher of the run that saved a state, and the
/// sequence number it would have sent next: a keyboard process that follows it on the feedback
/// topic takes that generation and continues from that number, so the reward process and the
/// recorder, which skip a message whose `seq` they have seen, take its presses. `None` if no
/// teacher has saved a state in this run (or none that this build reads).
pub(super) fn teacher_sequence(ctx: &RoleContext) -> Option<(u32, u64)> {
    let role = Role::Feedback;
    let dir = crate::pipeline::persist::state_dir(&ctx.dir);
    let prefix = format!("{}.g", role.name());
    let mut generations: Vec<u32> = std::fs::read_dir(&dir)
        .ok()?
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.strip_prefix(&prefix)?.strip_suffix(".state")?.parse().ok())
        .collect();
    generations.sort_unstable_by(|a, b| b.cmp(a));
    let hash = acrl_shared::state_file::config_hash(&ctx.cfg.to_toml());
    generations.into_iter().find_map(|g| {
        let path = dir.join(format!("{prefix}{g}.state"));
        let restored = acrl_shared::state_file::StateFile::read(&path, role.code(), hash).ok()??;
        let st: FeedbackState = postcard::from_bytes(&restored.payload).ok()?;
        Some((g, st.seq))
    })
}
