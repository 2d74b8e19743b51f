//! The `learner` role: Algorithm 1 in its own process. For each tick it takes the features
//! and the reward, runs the update and selects the action. Its state (every weight and trace,
//! the random stream, the last state `x(s)`) is saved after every tick, so a restarted learner
//! goes on from its last completed update. In realtime a reward that has not come soon after
//! the features is given up on: the learner acts without updating; EMG that has gone stale
//! makes the arm hold.

use crate::pipeline::context::{RoleContext, RoleResults, hop_histogram, record_hop, wait_attached, waitset};
use crate::pipeline::ipc::LOOP_BUFFER;
use crate::pipeline::persist::{Persist, Sent, TICK_PATH_RESEND};
use acrl_features::ActiveFeatures;
use acrl_learner::{ActorCritic, UpdateOutcome};
use acrl_shared::Mode;
use acrl_shared::clock::now_ns;
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::{Action, Features, Header, Reward, RoleStatus};
use acrl_shared::seeds::{Stream, stream_seed};
use acrl_shared::services::{Role, Topic};
use acrl_shared::world::tile_coder;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::time::Duration;

/// Rewards kept by tick, waiting for their features.
const REWARDS: usize = 64;
/// In realtime, how much of the deadline the learner waits for a late reward.
const REWARD_GRACE_SHARE: f64 = 0.25;

/// All the learner must not lose.
#[derive(Serialize, Deserialize)]
struct LearnerState {
    learner: ActorCritic,
    next_tick: u64,
    /// Ticks the arm was told to hold for stale EMG.
    held_stale: u64,
    /// The last action sent.
    sent: Sent<Action>,
    /// The newest generation of the reward process heard from.
    reward_generation: u32,
}

/// The rewards received, by tick. Once a reward of a newer generation (a restarted or
/// swapped-in reward process) has arrived, those of older ones are ignored: through a swap
/// the two processes overlap for a few ticks, and each tick must take its reward from one
/// source, never going back to the old one.
struct Rewards {
    by_tick: [Option<Reward>; REWARDS],
}

impl Rewards {
    fn take(&mut self, r: Reward, next_tick: u64, newest_generation: &mut u32) {
        if r.generation < *newest_generation {
            return;
        }
        *newest_generation = r.generation;
        if r.header.seq < next_tick {
            return;
        }
        let slot = &mut self.by_tick[(r.header.seq % REWARDS as u64) as usize];
        let newer = match slot {
            Some(old) if old.header.seq == r.header.seq => r.generation >= old.generation,
            _ => true,
        };
        if newer {
            *slot = Some(r);
        }
    }

    /// The reward of tick `k`, if one of the newest generation has come.
    fn of(&self, k: u64, newest_generation: u32) -> Option<Reward> {
        self.by_tick[(k % REWARDS as u64) as usize]
            .filter(|r| r.header.seq == k && r.generation >= newest_generation)
    }
}

pub fn run(ctx: &mut RoleContext) -> Result<u64, String> {
    let cfg = ctx.cfg.clone();
    let realtime = cfg.run.mode == Mode::Realtime;
    let grace_ns = (cfg.run.deadline_ms * 1e6 * REWARD_GRACE_SHARE) as u64;
    let stale_ticks = (cfg.run.emg_stale_ms * 1e-3 * cfg.run.rate_hz).ceil() as u32;
    let out = ctx.outbox::<Action>(Topic::Action)?;
    let features = ctx.ipc.inbox::<Features>(Topic::Features, LOOP_BUFFER)?;
    let rewards = ctx.ipc.inbox::<Reward>(Topic::Reward, LOOP_BUFFER)?;
    let refresh = ctx.refresh_listener()?;
    // Woken by the features; the reward (computed in parallel) is waited for only when it
    // has not arrived yet.
    let ws = waitset()?;
    let g_features = ws.attach_notification(features.listener()).map_err(|e| format!("{e:?}"))?;
    let g_refresh = ws.attach_notification(&refresh).map_err(|e| format!("{e:?}"))?;
    let on_features = [(&g_features, features.listener()), (&g_refresh, &refresh)];
    let ws_reward = waitset()?;
    let g_reward = ws_reward.attach_notification(rewards.listener()).map_err(|e| format!("{e:?}"))?;
    let g_refresh2 = ws_reward.attach_notification(&refresh).map_err(|e| format!("{e:?}"))?;
    let on_reward = [(&g_reward, rewards.listener()), (&g_refresh2, &refresh)];
    let tiles = tile_coder(&cfg);
    let learner = ActorCritic::new(
        &cfg.learner,
        tiles.num_features(),
        tiles.num_active(),
        1,
        stream_seed(cfg.run.seed, Stream::Learner),
    )
    .map_err(|e| e.to_string())?;
    let fresh = LearnerState {
        learner,
        next_tick: 0,
        held_stale: 0,
        sent: Sent::new(TICK_PATH_RESEND),
        reward_generation: 0,
    };
    let (mut persist, restored) = Persist::open(ctx, &fresh)?;
    let resumed = restored.is_some();
    let mut st = restored.map_or(fresh, |(_, s)| s);
    let mut hop_features = hop_histogram(Topic::Features, Role::Learner);
    let mut hop_reward = hop_histogram(Topic::Reward, Role::Learner);
    ctx.announce(RoleStatus::READY, st.next_tick);
    if resumed {
        st.sent.resend(&out)?;
    }

    let mut got = Rewards { by_tick: [None; REWARDS] };
    let drain_rewards = |got: &mut Rewards, st: &mut LearnerState, hop: &mut LatencyHistogram| {
        while let Some(rw) = rewards.receive()? {
            if rw.header.is_warmup() {
                continue;
            }
            record_hop(hop, &rw.header, now_ns());
            got.take(rw, st.next_tick, &mut st.reward_generation);
        }
        Ok::<(), String>(())
    };
    let mut pending: VecDeque<(Features, u64)> = VecDeque::with_capacity(LOOP_BUFFER);
    let mut stop = false;
    while !stop {
        let woken = wait_attached(&ws, &on_features, None)?;
        stop = woken.stop;
        if woken.fired(1) {
            out.refresh();
        }
        drain_rewards(&mut got, &mut st, &mut hop_reward)?;
        while let Some(f) = features.receive()? {
            if f.header.is_warmup() {
                out.send(Action { header: f.header, ..Action::default() })?;
                continue;
            }
            let now = now_ns();
            record_hop(&mut hop_features, &f.header, now);
            if f.header.is_end() || f.header.seq >= st.next_tick {
                pending.push_back((f, now));
            }
        }
        if realtime && pending.len() > 1 {
            // Only the newest tick can still meet its deadline (a restarted learner finds a
            // backlog in the history): the older ones are dropped.
            let keep = pending.iter().rposition(|(f, _)| !f.header.is_end()).unwrap_or(0);
            let end = pending.iter().any(|(f, _)| f.header.is_end());
            let newest = pending[keep];
            pending.clear();
            pending.push_back(newest);
            if end {
                pending.push_back((
                    Features { header: Header::default().with_flags(Header::END), ..Features::default() },
                    0,
                ));
            }
        }
        while let Some((f, arrived)) = pending.pop_front() {
            if f.header.is_end() {
                return finish(ctx, &st, hop_features, hop_reward);
            }
            let k = f.header.seq;
            if k < st.next_tick {
                continue;
            }
            if k > st.next_tick {
                // Ticks were missed (realtime, after an outage): no update spans the gap.
                st.learner.interrupt();
            }
            // Lockstep waits for the reward as long as it takes; realtime for a grace period.
            while got.of(k, st.reward_generation).is_none() && !stop {
                let timeout = if realtime {
                    let left = (arrived + grace_ns).saturating_sub(now_ns());
                    if left == 0 {
                        break;
                    }
                    Some(Duration::from_nanos(left))
                } else {
                    None
                };
                let w = wait_attached(&ws_reward, &on_reward, timeout)?;
                stop = w.stop;
                if w.fired(1) {
                    out.refresh();
                }
                drain_rewards(&mut got, &mut st, &mut hop_reward)?;
            }
            if stop {
                break;
            }
            let reward = got.of(k, st.reward_generation);
            let x = ActiveFeatures::from_slice(&f.active[..(f.n_active as usize).min(f.active.len())])
                .ok_or("features sample with too many active indices")?;
            if x.end() > st.learner.num_features() {
                let n = st.learner.num_features();
                return Err(format!("features sample of tick {k} names feature {} of {n}", x.end() - 1));
            }
            let (acts, outcome) = st.learner.step(reward.map(|r| r.total), &x);
            let act = acts[0];
            let (update, delta) = match outcome {
                UpdateOutcome::FirstTick => (Action::FIRST_TICK, 0.0),
                UpdateOutcome::Updated { delta } => (Action::UPDATED, delta),
                UpdateOutcome::SkippedNoReward => (Action::SKIPPED, 0.0),
            };
            let hold = u32::from(realtime && f.emg_age > stale_ticks);
            st.held_stale += u64::from(hold);
            let header = Header::new(k, f.header.t_origin_ns, now_ns());
            st.sent.send(
                &out,
                Action {
                    header,
                    a: act.a,
                    mu: act.mu,
                    sigma: act.sigma,
                    delta,
                    update,
                    hold,
                    reward_source: reward.map_or(u32::MAX, |r| r.source),
                    reward_generation: reward.map_or(u32::MAX, |r| r.generation),
                },
            )?;
            st.next_tick = k + 1;
            persist.save(k, &st)?;
            ctx.progress(k);
        }
    }
    finish(ctx, &st, hop_features, hop_reward)
}

fn finish(
    ctx: &RoleContext,
    st: &LearnerState,
    hop_features: LatencyHistogram,
    hop_reward: LatencyHistogram,
) -> Result<u64, String> {
    let mut results =
        RoleResults { ticks: st.next_tick, histograms: vec![hop_features, hop_reward], ..Default::default() };
    results.extra.insert("learner_digest".into(), st.learner.digest().into());
    results.extra.insert("updates".into(), st.learner.updates().into());
    results.extra.insert("skipped_updates".into(), st.learner.skipped_updates().into());
    results.extra.insert("held_for_stale_emg".into(), st.held_stale.into());
    ctx.write_results(&results)?;
    Ok(st.next_tick)
}
