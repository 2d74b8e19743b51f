//! The `reward` role: each tick's reward from the joint state and, for the human conditions,
//! the presses due on that tick, smeared by the decayed human trace. In lockstep with the
//! simulated teacher it waits until the teacher has closed the tick, so every press lands on
//! the same tick as in the in-process experiment. Its state is saved after every tick; a
//! process of a newer generation (a restart, or a hot swap to another source) takes it over.

use crate::pipeline::context::{RoleContext, RoleResults, hop_histogram, record_hop, wait_attached, waitset};
use crate::pipeline::ipc::{Inbox, LOOP_BUFFER};
use crate::pipeline::persist::{Persist, Sent, TICK_PATH_RESEND};
use acrl_reward::{HumanTrace, RewardSource};
use acrl_shared::clock::now_ns;
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::{Header, HumanFeedback, JointState, Reward, RoleStatus, Sources};
use acrl_shared::services::{Role, Topic};
use acrl_shared::{HumanSource, Mode};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// All the reward source must not lose.
#[derive(Serialize, Deserialize)]
struct RewardState {
    next_tick: u64,
    trace: HumanTrace,
    /// Presses received and not yet due: `(due tick, value, generation of their source)`.
    presses: Vec<(u64, f64, u32)>,
    /// Every press due at or before this tick has arrived (the teacher's marks).
    closed_through: Option<u64>,
    /// The newest feedback message taken: `(generation, seq)`.
    feedback_seen: Option<(u32, u64)>,
    presses_used: u64,
    /// The last reward sent.
    sent: Sent<Reward>,
}

impl RewardState {
    /// Takes one feedback message. Messages of an older generation than one already seen are
    /// ignored; when a newer generation (a restarted or swapped-in feedback process) starts,
    /// the presses it will send again are dropped from the older one.
    fn take(&mut self, f: &HumanFeedback) {
        match self.feedback_seen {
            Some((g, s)) if f.generation < g || (f.generation == g && f.header.seq <= s) => return,
            Some((g, _)) if f.generation > g => {
                self.presses.retain(|&(due, _, _)| due < f.due_tick || due == HumanFeedback::NEXT_TICK);
                self.closed_through = None;
            }
            _ => {}
        }
        self.feedback_seen = Some((f.generation, f.header.seq));
        match f.kind {
            HumanFeedback::PRESS => self.presses.push((f.due_tick, f.value, f.generation)),
            HumanFeedback::CLOSED => self.closed_through = self.closed_through.max(Some(f.due_tick)),
            _ => {}
        }
    }

    /// Removes and sums the presses due at or before tick `k` (a live press is due on the
    /// next tick).
    fn take_due(&mut self, k: u64) -> (f64, u32) {
        let mut r_h = 0.0;
        let mut n = 0u32;
        self.presses.retain(|&(due, value, _)| {
            let now = due == HumanFeedback::NEXT_TICK || due <= k;
            if now {
                r_h += value;
                n += 1;
            }
            !now
        });
        (r_h, n)
    }
}

/// Drains the feedback inbox into the state.
fn drain_feedback(
    feedback: &Inbox<HumanFeedback>,
    st: &mut RewardState,
    hop: &mut LatencyHistogram,
) -> Result<(), String> {
    while let Some(f) = feedback.receive()? {
        record_hop(hop, &f.header, now_ns());
        st.take(&f);
    }
    Ok(())
}

/// This process's reward source: the one it was started for (a swap), else the config's.
pub fn run(ctx: &mut RoleContext, source: Option<RewardSource>) -> Result<u64, String> {
    let cfg = ctx.cfg.clone();
    let source = source.unwrap_or(cfg.run.reward);
    let lockstep = cfg.run.mode == Mode::Lockstep;
    let mut human = cfg.run.human;
    let out = ctx.outbox::<Reward>(Topic::Reward)?;
    let joints = ctx.ipc.inbox::<JointState>(Topic::JointState, LOOP_BUFFER)?;
    let feedback = ctx.ipc.inbox::<HumanFeedback>(Topic::Feedback, LOOP_BUFFER)?;
    let sources = ctx.ipc.inbox::<Sources>(Topic::Sources, 4)?;
    let refresh = ctx.refresh_listener()?;
    // Woken by the ticks; the teacher's marks come a tick ahead and are waited for only when
    // one is late.
    let ws = waitset()?;
    let g_joint = ws.attach_notification(joints.listener()).map_err(|e| format!("{e:?}"))?;
    let g_refresh = ws.attach_notification(&refresh).map_err(|e| format!("{e:?}"))?;
    let on_tick = [(&g_joint, joints.listener()), (&g_refresh, &refresh)];
    let ws_marks = waitset()?;
    let g_marks = ws_marks.attach_notification(feedback.listener()).map_err(|e| format!("{e:?}"))?;
    let g_refresh2 = ws_marks.attach_notification(&refresh).map_err(|e| format!("{e:?}"))?;
    let on_marks = [(&g_marks, feedback.listener()), (&g_refresh2, &refresh)];
    let mut hop_joint = hop_histogram(Topic::JointState, Role::Reward);
    let mut hop_feedback = hop_histogram(Topic::Feedback, Role::Reward);

    let fresh = RewardState {
        next_tick: 0,
        trace: HumanTrace::default(),
        presses: Vec::with_capacity(64),
        closed_through: None,
        feedback_seen: None,
        presses_used: 0,
        sent: Sent::new(TICK_PATH_RESEND),
    };
    let (mut persist, restored) = Persist::open(ctx, &fresh)?;
    let resumed = restored.is_some();
    let mut st = restored.map_or(fresh, |(_, s)| s);
    ctx.announce(RoleStatus::READY, st.next_tick);
    if resumed {
        st.sent.resend(&out)?;
    }

    let mut pending: VecDeque<JointState> = VecDeque::with_capacity(LOOP_BUFFER);
    let mut delivered = false;
    let mut stop = false;
    while !stop {
        let woken = wait_attached(&ws, &on_tick, None)?;
        stop = woken.stop;
        if woken.fired(1) {
            out.refresh();
        }
        while let Some(s) = sources.receive()? {
            human = HumanSource::from_code(s.human_source).unwrap_or(human);
        }
        drain_feedback(&feedback, &mut st, &mut hop_feedback)?;
        while let Some(js) = joints.receive()? {
            if js.header.is_warmup() {
                out.send(Reward { header: js.header, ..Reward::default() })?;
                continue;
            }
            record_hop(&mut hop_joint, &js.header, now_ns());
            if js.header.is_end() || js.header.seq >= st.next_tick {
                pending.push_back(js);
            }
        }
        while let Some(js) = pending.pop_front() {
            if js.header.is_end() {
                return finish(ctx, &st, source, hop_joint, hop_feedback);
            }
            let k = js.header.seq;
            if k < st.next_tick {
                continue;
            }
            let wait_for_marks = lockstep && human == HumanSource::Teacher;
            while wait_for_marks && st.closed_through.is_none_or(|c| c < k) && !stop {
                let w = wait_attached(&ws_marks, &on_marks, None)?;
                stop = w.stop;
                if w.fired(1) {
                    out.refresh();
                }
                drain_feedback(&feedback, &mut st, &mut hop_feedback)?;
            }
            if stop {
                break;
            }
            let (r_h, n) = st.take_due(k);
            st.presses_used += u64::from(n);
            let h = st.trace.tick(cfg.reward.human_decay, r_h);
            let parts = source.reward(&cfg.reward, js.theta, js.target, h);
            let header = Header::new(k, js.header.t_origin_ns, now_ns());
            st.sent.send(
                &out,
                Reward {
                    header,
                    total: parts.total,
                    env: parts.env,
                    human: parts.human,
                    presses: n,
                    source: u32::from(source.code()),
                    generation: ctx.generation,
                    reserved: 0,
                },
            )?;
            st.next_tick = k + 1;
            persist.save(k, &st)?;
            ctx.progress(k);
            if !delivered {
                // A swapped-in source tells the supervisor it delivers, so the old one can go.
                ctx.announce(RoleStatus::RUNNING, k);
                delivered = true;
            }
        }
    }
    finish(ctx, &st, source, hop_joint, hop_feedback)
}

fn finish(
    ctx: &RoleContext,
    st: &RewardState,
    source: RewardSource,
    hop_joint: LatencyHistogram,
    hop_feedback: LatencyHistogram,
) -> Result<u64, String> {
    let mut results =
        RoleResults { ticks: st.next_tick, histograms: vec![hop_joint, hop_feedback], ..Default::default() };
    results.extra.insert("presses".into(), st.presses_used.into());
    results.extra.insert("source".into(), source.name().into());
    ctx.write_results(&results)?;
    Ok(st.next_tick)
}
