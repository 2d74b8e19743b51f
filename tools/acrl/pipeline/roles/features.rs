//! The `features` role: normalizes the state `<theta, s_emg>` of each tick and tile-codes it
//! into the active features `x(s)`. In lockstep it uses the EMG sample that closes the tick
//! (taken ticks ahead, so normally already there); in realtime it uses the latest EMG value
//! and says how old it is.

use crate::pipeline::context::{RoleContext, RoleResults, hop_histogram, record_hop, wait_attached, waitset};
use crate::pipeline::ipc::LOOP_BUFFER;
use crate::pipeline::persist::{Persist, Sent, TICK_PATH_RESEND};
use acrl_shared::Mode;
use acrl_shared::clock::now_ns;
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::{EmgSample, Features, Header, JointState, MAX_ACTIVE, RoleStatus};
use acrl_shared::services::{Role, Topic};
use acrl_shared::world::{StateNormalizer, tile_coder};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// `s_emg` of the last ticks whose EMG is complete, by tick.
const CLOSED: usize = 64;

/// The EMG seen so far and how far the coding has got: all this role must not lose.
#[derive(Serialize, Deserialize)]
struct FeaturesState {
    next_tick: u64,
    /// `(tick, s_emg)` of the ticks whose EMG is complete, at `tick % CLOSED`.
    closed: Vec<(u64, f64)>,
    latest: f64,
    latest_t: Option<u64>,
    /// The newest EMG sample taken (a restarted EMG process sends some again).
    emg_seq: Option<u64>,
    stale_ticks: u64,
    /// The last features sent.
    sent: Sent<Features>,
}

impl FeaturesState {
    fn take(&mut self, e: &EmgSample) {
        if self.emg_seq.is_some_and(|s| e.header.seq <= s) {
            return;
        }
        self.emg_seq = Some(e.header.seq);
        self.latest = e.s_emg;
        self.latest_t = Some(e.header.t_origin_ns);
        if e.closes_tick != 0 {
            self.closed[(e.tick % CLOSED as u64) as usize] = (e.tick, e.s_emg);
        }
    }

    fn closed(&self, tick: u64) -> Option<f64> {
        let (t, s) = self.closed[(tick % CLOSED as u64) as usize];
        (t == tick).then_some(s)
    }
}

pub fn run(ctx: &mut RoleContext) -> Result<u64, String> {
    let cfg = ctx.cfg.clone();
    let lockstep = cfg.run.mode == Mode::Lockstep;
    let period_ns = 1e9 / cfg.run.rate_hz;
    let out = ctx.outbox::<Features>(Topic::Features)?;
    let joints = ctx.ipc.inbox::<JointState>(Topic::JointState, LOOP_BUFFER)?;
    let emg_in = ctx.ipc.inbox::<EmgSample>(Topic::Emg, LOOP_BUFFER)?;
    let refresh = ctx.refresh_listener()?;
    // Woken by the ticks; the EMG is waited for only when a tick's EMG is late.
    let ws = waitset()?;
    let g_joint = ws.attach_notification(joints.listener()).map_err(|e| format!("{e:?}"))?;
    let g_refresh = ws.attach_notification(&refresh).map_err(|e| format!("{e:?}"))?;
    let on_tick = [(&g_joint, joints.listener()), (&g_refresh, &refresh)];
    let ws_emg = waitset()?;
    let g_emg = ws_emg.attach_notification(emg_in.listener()).map_err(|e| format!("{e:?}"))?;
    let g_refresh2 = ws_emg.attach_notification(&refresh).map_err(|e| format!("{e:?}"))?;
    let on_emg = [(&g_emg, emg_in.listener()), (&g_refresh2, &refresh)];
    let tiles = tile_coder(&cfg);
    let norm = StateNormalizer::new(&cfg);
    let mut hop_joint = hop_histogram(Topic::JointState, Role::Features);
    let mut hop_emg = hop_histogram(Topic::Emg, Role::Features);

    let fresh = FeaturesState {
        next_tick: 0,
        closed: vec![(u64::MAX, 0.0); CLOSED],
        latest: 0.0,
        latest_t: None,
        emg_seq: None,
        stale_ticks: 0,
        sent: Sent::new(TICK_PATH_RESEND),
    };
    let (mut persist, restored) = Persist::open(ctx, &fresh)?;
    let resumed = restored.is_some();
    let mut st = restored.map_or(fresh, |(_, s)| s);
    ctx.announce(RoleStatus::READY, st.next_tick);
    if resumed {
        st.sent.resend(&out)?;
    }

    let drain_emg = |st: &mut FeaturesState, hop: &mut LatencyHistogram| -> Result<(), String> {
        while let Some(e) = emg_in.receive()? {
            record_hop(hop, &e.header, now_ns());
            st.take(&e);
        }
        Ok(())
    };
    let mut pending: VecDeque<JointState> = VecDeque::with_capacity(LOOP_BUFFER);
    let mut stop = false;
    while !stop {
        let woken = wait_attached(&ws, &on_tick, None)?;
        stop = woken.stop;
        if woken.fired(1) {
            out.refresh();
        }
        drain_emg(&mut st, &mut hop_emg)?;
        while let Some(js) = joints.receive()? {
            if js.header.is_warmup() {
                out.send(Features { header: js.header, ..Features::default() })?;
                continue;
            }
            record_hop(&mut hop_joint, &js.header, now_ns());
            // A tick already coded (a restarted arm sends it again) changes nothing.
            if js.header.is_end() || js.header.seq >= st.next_tick {
                pending.push_back(js);
            }
        }
        while let Some(js) = pending.pop_front() {
            let k = js.header.seq;
            if js.header.is_end() {
                let header = Header::new(k, js.header.t_origin_ns, now_ns()).with_flags(Header::END);
                out.send(Features { header, ..Features::default() })?;
                return finish(ctx, &st, hop_joint, hop_emg);
            }
            if k < st.next_tick {
                continue;
            }
            let (s_emg, age) = if lockstep {
                let mut s = st.closed(k);
                while s.is_none() && !stop {
                    let w = wait_attached(&ws_emg, &on_emg, None)?;
                    stop = w.stop;
                    if w.fired(1) {
                        out.refresh();
                    }
                    drain_emg(&mut st, &mut hop_emg)?;
                    s = st.closed(k);
                }
                match s {
                    Some(s) => (s, 0),
                    None => break,
                }
            } else {
                let age = st.latest_t.map_or(u32::MAX, |t| {
                    (js.header.t_origin_ns.saturating_sub(t) as f64 / period_ns) as u32
                });
                (st.latest, age)
            };
            if age > 0 {
                st.stale_ticks += 1;
            }
            let (u_theta, u_emg) = norm.normalize(js.theta, s_emg);
            let x = tiles.encode(u_theta, u_emg);
            let mut active = [0u32; MAX_ACTIVE];
            active[..x.len()].copy_from_slice(x.as_slice());
            let header = Header::new(k, js.header.t_origin_ns, now_ns());
            st.sent.send(
                &out,
                Features {
                    header,
                    theta: js.theta,
                    s_emg,
                    u_theta,
                    u_emg,
                    active,
                    n_active: x.len() as u32,
                    emg_age: age,
                },
            )?;
            st.next_tick = k + 1;
            persist.save(k, &st)?;
            ctx.progress(k);
        }
    }
    finish(ctx, &st, hop_joint, hop_emg)
}

fn finish(
    ctx: &RoleContext,
    st: &FeaturesState,
    hop_joint: LatencyHistogram,
    hop_emg: LatencyHistogram,
) -> Result<u64, String> {
    let mut results =
        RoleResults { ticks: st.next_tick, histograms: vec![hop_joint, hop_emg], ..Default::default() };
    results.extra.insert("stale_emg_ticks".into(), st.stale_ticks.into());
    ctx.write_results(&results)?;
    Ok(st.next_tick)
}
