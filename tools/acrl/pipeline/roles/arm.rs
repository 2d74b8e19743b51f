//! The `arm` role: the clock of the loop. Each tick it senses the joint and the target,
//! publishes the joint state, waits for the learner's action for that tick and applies it.
//! In realtime mode ticks start on absolute deadlines and an action that misses the deadline
//! is not applied: the arm holds. Its state (angle, tick, tracking error) is saved after every
//! tick, so a restarted arm goes on from the last tick it completed.
//!
//! The joint is the simulated one of `processes/arm` or, with `devices.arm = dynamixel:PATH`,
//! a Dynamixel servo: its present position is the sensed angle, the action's increment its
//! goal, a hold makes the sensed angle the goal, and its torque goes off when the role ends.
//! A servo that is lost (gone, silent, or failing `devices.dynamixel.max_failures` transfers in
//! a row) ends the run at the tick it was lost: the arm says so, holds (it sends nothing more),
//! ends the loop as at the last tick and reports the fault in its results.

use crate::devices::{self, DeviceError, dynamixel::DynamixelArm, seconds};
use crate::pipeline::context::{RoleContext, RoleResults, hop_histogram, record_hop, wait_attached, waitset};
use crate::pipeline::ipc::{Inbox, LOOP_BUFFER, Outbox, Svc};
use crate::pipeline::pace::{self, OffPathWake};
use crate::pipeline::persist::{Persist, Sent};
use acrl_arm::{ArmModel, TrackingError, Trajectory};
use acrl_shared::clock::{now_ns, sleep_until_ns};
use acrl_shared::devices::ArmBackend;
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::{Action, Header, JointState, RoleStatus};
use acrl_shared::seeds::{Stream, stream_seed};
use acrl_shared::services::{Role, Topic};
use acrl_shared::world::tick_time;
use acrl_shared::{Config, Mode};
use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// How long the warm-up round may take.
const WARMUP_TIMEOUT: Duration = Duration::from_secs(10);

/// What the arm must not lose across a crash.
#[derive(Serialize, Deserialize)]
struct ArmState {
    /// The next tick to sense.
    next_tick: u64,
    /// When tick 0 sensed (realtime ticks are `epoch + k * period`).
    epoch_ns: u64,
    arm: ArmModel,
    tracking: TrackingError,
    misses: u64,
    held: u64,
    /// The last joint states sent ([`pace::arm_resend`]): a restarted arm sends them again,
    /// for the roles that read them behind the tick (the teacher, woken every few ticks, must
    /// see every tick; the joint states a dead arm had sent and it had not read yet died with
    /// the arm).
    sent: Sent<JointState>,
}

/// What moves the joint: the simulated one kept in [`ArmState`], or a servo.
enum Actuator {
    Sim,
    Servo(Box<Servo>),
}

/// A servo and what went wrong with it.
struct Servo {
    arm: DynamixelArm,
    /// Transfers that failed (each one a held tick or a stale angle).
    errors: u64,
    /// Why and at which tick the servo was given up.
    lost: Option<(String, u64)>,
}

impl Actuator {
    /// The joint of `cfg`: for a servo, opened, torqued and (on a first start, with
    /// `devices.dynamixel.home`) moved to `arm.theta_0`; a restarted arm takes the servo
    /// where it stands.
    fn open(cfg: &Config, resumed: bool) -> Result<Self, String> {
        let ArmBackend::Dynamixel { path } = &cfg.devices.arm else { return Ok(Self::Sim) };
        let p = &cfg.devices.dynamixel;
        let mut arm = DynamixelArm::open(path, p, &cfg.arm)?;
        let info = arm.info();
        let (lo, hi) = info.tick_range;
        eprintln!(
            "acrl arm: {} (model {}, firmware {}) id {} on {}, goals within ticks {lo}..={hi}",
            info.model_name,
            info.model,
            info.firmware,
            p.id,
            path.display()
        );
        if p.home && !resumed {
            let at = arm.home(cfg.arm.theta_0, devices::HOME_TOLERANCE, seconds(p.home_timeout_s))?;
            eprintln!("acrl arm: homed to {at:.4} rad");
        }
        Ok(Self::Servo(Box::new(Servo { arm, errors: 0, lost: None })))
    }

    /// The angle of tick `k`: the simulated joint's, or the servo's present position (its last
    /// one if this read fails).
    fn sense(&mut self, st: &ArmState, k: u64) -> f64 {
        match self {
            Self::Sim => st.arm.theta(),
            Self::Servo(s) => match s.arm.sense() {
                Ok(theta) => theta,
                Err(e) => {
                    s.trouble(&e, k);
                    s.arm.theta()
                }
            },
        }
    }

    /// Applies the increment `a`; false if the servo did not take it (the joint holds).
    fn apply(&mut self, st: &mut ArmState, a: f64, k: u64) -> bool {
        match self {
            Self::Sim => {
                st.arm.apply(a);
                true
            }
            Self::Servo(s) => s.arm.apply(a).map_err(|e| s.trouble(&e, k)).is_ok(),
        }
    }

    /// Holds the joint where it was sensed.
    fn hold(&mut self, k: u64) {
        if let Self::Servo(s) = self
            && let Err(e) = s.arm.hold()
        {
            s.trouble(&e, k);
        }
    }

    /// The angle the joint has got to after the last tick: a servo is read once more (its
    /// last angle if it is lost or the read fails).
    fn final_theta(&mut self, st: &ArmState) -> f64 {
        match self {
            Self::Sim => st.arm.theta(),
            Self::Servo(s) if s.lost.is_some() => s.arm.theta(),
            Self::Servo(s) => s.arm.sense().unwrap_or_else(|_| s.arm.theta()),
        }
    }

    /// True once the servo is given up.
    fn lost(&self) -> bool {
        matches!(self, Self::Servo(s) if s.lost.is_some())
    }

    /// Lets the servo go (torque off) and adds what became of it to the arm's results.
    fn close(self, extra: &mut std::collections::BTreeMap<String, serde_json::Value>) {
        let Self::Servo(s) = self else { return };
        let Servo { arm, errors, lost } = *s;
        let info = arm.info().clone();
        let torque_off = match arm.close() {
            Ok(()) => true,
            Err(_) if lost.is_some() => {
                eprintln!("acrl arm: the servo is lost: its torque could not be turned off");
                false
            }
            Err(e) => {
                eprintln!("acrl arm: {e}");
                false
            }
        };
        let servo = serde_json::json!({
            "model": info.model_name,
            "model_number": info.model,
            "firmware": info.firmware,
            "tick_range": [info.tick_range.0, info.tick_range.1],
            "errors": errors,
            "torque_off": torque_off,
        });
        extra.insert("servo".into(), servo);
        if let Some((fault, tick)) = lost {
            extra.insert("device_fault".into(), fault.into());
            extra.insert("device_lost_at_tick".into(), tick.into());
        }
    }
}

impl Servo {
    /// Counts a failed transfer at tick `k`; the first one that gives the servo up is said once.
    fn trouble(&mut self, e: &DeviceError, k: u64) {
        self.errors += 1;
        if !e.is_lost() {
            eprintln!("acrl arm: tick {k}: {e} (holding)");
        } else if self.lost.is_none() {
            eprintln!("acrl arm: {e}: holding, the run ends at tick {k}");
            self.lost = Some((e.message.clone(), k));
        }
    }
}

pub fn run(ctx: &mut RoleContext) -> Result<u64, String> {
    let cfg = ctx.cfg.clone();
    let steps = cfg.run.steps;
    let realtime = cfg.run.mode == Mode::Realtime;
    let period_ns = (1e9 / cfg.run.rate_hz) as u64;
    let deadline_ns = (cfg.run.deadline_ms * 1e6) as u64;

    let joint_out = ctx.outbox::<JointState>(Topic::JointState)?;
    let off_path = OffPathWake::open(&ctx.ipc, &cfg)?;
    let action_in = ctx.ipc.inbox::<Action>(Topic::Action, LOOP_BUFFER)?;
    let refresh = ctx.refresh_listener()?;
    let ws = waitset()?;
    let g_action = ws.attach_notification(action_in.listener()).map_err(|e| format!("{e:?}"))?;
    let g_refresh = ws.attach_notification(&refresh).map_err(|e| format!("{e:?}"))?;
    let attached = [(&g_action, action_in.listener()), (&g_refresh, &refresh)];

    let fresh = ArmState {
        next_tick: 0,
        epoch_ns: 0,
        arm: ArmModel::new(&cfg.arm, stream_seed(cfg.run.seed, Stream::Arm)),
        tracking: TrackingError::new(steps),
        misses: 0,
        held: 0,
        sent: Sent::new(pace::arm_resend(&cfg)),
    };
    let (mut persist, restored) = Persist::open(ctx, &fresh)?;
    let resumed = restored.is_some();
    let mut st = restored.map_or(fresh, |(_, s)| s);
    let traj = Trajectory::new(&cfg.target);
    let mut sense_to_act = LatencyHistogram::new("sense_to_act");
    let mut hop = hop_histogram(Topic::Action, Role::Arm);
    let mut act = Actuator::open(&cfg, resumed)?;
    ctx.announce(RoleStatus::READY, st.next_tick);

    if !resumed {
        if !warm_up(&joint_out, &off_path, &action_in, &ws, &attached)? {
            return Err("interrupted during the warm-up round".into());
        }
        st.epoch_ns = now_ns();
    } else if realtime {
        // Time went on while the arm was down: the ticks it missed are gone (the joint held).
        let now_tick = (now_ns().saturating_sub(st.epoch_ns) / period_ns).min(steps);
        if now_tick > st.next_tick {
            let skipped = now_tick - st.next_tick;
            st.misses += skipped;
            st.held += skipped;
            st.next_tick = now_tick;
        }
    }

    if resumed {
        st.sent.resend(&joint_out)?;
        off_path.now();
    }
    let started = now_ns();
    let first = st.next_tick;
    let mut interrupted = false;
    while st.next_tick < steps {
        let k = st.next_tick;
        if realtime {
            sleep_until_ns(st.epoch_ns + k * period_ns);
        }
        let t_sense = now_ns();
        let theta = act.sense(&st, k);
        if act.lost() {
            // Tick k never sensed: the run ends before it.
            break;
        }
        let target = traj.target(tick_time(k, cfg.run.rate_hz));
        let header = Header::new(k, t_sense, now_ns());
        st.sent
            .send(&joint_out, JointState { header, theta, target, misses: st.misses as u32, reserved: 0 })?;
        off_path.tick(k);

        // This tick's action: until the deadline in realtime, for as long as it takes in
        // lockstep (a restarted learner sends it, or has sent it already: then it comes as
        // history once the supervisor asks everybody to refresh).
        let due = t_sense + deadline_ns;
        let mut action = None;
        loop {
            while let Some(a) = action_in.receive()? {
                if a.header.is_warmup() {
                    continue;
                }
                record_hop(&mut hop, &a.header, now_ns());
                if a.header.seq == k {
                    action = Some(a);
                }
            }
            if action.is_some() {
                break;
            }
            let timeout = if realtime {
                let left = due.saturating_sub(now_ns());
                if left == 0 {
                    break;
                }
                Some(Duration::from_nanos(left))
            } else {
                None
            };
            let woken = wait_attached(&ws, &attached, timeout)?;
            if woken.fired(1) {
                joint_out.refresh();
                off_path.now();
            }
            if woken.stop {
                interrupted = true;
                break;
            }
        }
        if interrupted {
            break;
        }
        tick_done(&mut st, &mut act, k, theta - target, action, t_sense, deadline_ns, &mut sense_to_act);
        persist.save(k, &st)?;
        if act.lost() {
            break;
        }
        ctx.progress(st.next_tick);
    }
    let elapsed_s = (now_ns() - started) as f64 / 1e9;
    let header = Header::new(st.next_tick, now_ns(), now_ns()).with_flags(Header::END);
    joint_out.send(JointState {
        header,
        theta: act.final_theta(&st),
        misses: st.misses as u32,
        ..Default::default()
    })?;
    off_path.now();

    let mae = st.tracking.mae();
    let done = st.next_tick;
    let mut results = RoleResults { ticks: done, histograms: vec![sense_to_act, hop], ..Default::default() };
    let extra = &mut results.extra;
    extra.insert("mae_all".into(), mae.mae_all.into());
    extra.insert("mae_last10k".into(), mae.mae_last10k.into());
    extra.insert("mae_last5k".into(), mae.mae_last5k.into());
    extra.insert("deadline_ns".into(), deadline_ns.into());
    extra.insert("deadline_misses".into(), st.misses.into());
    extra.insert("held_ticks".into(), st.held.into());
    extra.insert("elapsed_s".into(), elapsed_s.into());
    let rate = (done - first) as f64 / elapsed_s.max(1e-9);
    extra.insert("steps_per_second".into(), rate.into());
    extra.insert("interrupted".into(), interrupted.into());
    extra.insert("device".into(), cfg.devices.arm.to_string().into());
    act.close(extra);
    ctx.write_results(&results)?;
    Ok(done)
}

/// Closes tick `k`: records its tracking error, applies the action (or holds) and counts a
/// miss when it came too late.
#[allow(clippy::too_many_arguments)]
fn tick_done(
    st: &mut ArmState,
    act: &mut Actuator,
    k: u64,
    error: f64,
    action: Option<Action>,
    t_sense: u64,
    deadline_ns: u64,
    sense_to_act: &mut LatencyHistogram,
) {
    st.tracking.record(k, error);
    match action {
        Some(a) if a.hold == 0 => {
            if act.apply(st, a.a, k) {
                let latency = now_ns() - t_sense;
                sense_to_act.record(latency);
                if latency > deadline_ns {
                    st.misses += 1;
                }
            } else {
                st.held += 1;
            }
        }
        Some(_) => {
            act.hold(k);
            st.held += 1;
        }
        None => {
            // Missed in realtime: hold position; a late action for this tick is ignored.
            act.hold(k);
            st.misses += 1;
            st.held += 1;
        }
    }
    st.next_tick = k + 1;
}

/// Sends the warm-up joint state and waits until its action comes back: one round of the loop
/// that makes every process connect to every service before tick 0, so the first ticks do not
/// pay for setting up shared memory. Returns false if the process was asked to stop.
fn warm_up(
    joint_out: &Outbox<JointState>,
    off_path: &OffPathWake,
    action_in: &Inbox<Action>,
    ws: &WaitSet<Svc>,
    attached: &[(&WaitSetGuard<'_, '_, Svc>, &iceoryx2::port::listener::Listener<Svc>)],
) -> Result<bool, String> {
    let now = now_ns();
    let header = Header::new(0, now, now).with_flags(Header::WARMUP);
    joint_out.send(JointState { header, ..Default::default() })?;
    off_path.now();
    let until = now + WARMUP_TIMEOUT.as_nanos() as u64;
    loop {
        while let Some(a) = action_in.receive()? {
            if a.header.is_warmup() {
                return Ok(true);
            }
        }
        let left = until.saturating_sub(now_ns());
        if left == 0 {
            return Err(format!(
                "the loop did not close within {WARMUP_TIMEOUT:?} of warm-up: is every role running? (see the logs)"
            ));
        }
        if wait_attached(ws, attached, Some(Duration::from_nanos(left)))?.stop {
            return Ok(false);
        }
    }
}
