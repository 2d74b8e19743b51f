//! The `emg` role: EMG acquisition and conditioning. It publishes every raw sample with the
//! conditioned `s_emg` after it. In lockstep it is driven by the ticks (the samples of tick
//! `k + EMG_LEAD` are taken when tick k starts, so they are ready long before that tick
//! senses, and no tick waits for this process's wake-up on the other CPU); in realtime it
//! samples on its own absolute 200 Hz deadlines from the first tick on.
//!
//! The raw samples come from the simulated person or, as `devices.emg` says, from a Myo
//! armband (realtime only: it streams at its own 200 Hz) or from a replayed recording (in
//! lockstep, and in realtime with `devices.replay.pace = "lockstep"`, each tick takes the
//! samples the EMG rate gives it; in realtime with `pace = "recorded"` they go out at their
//! recorded times). Every source's samples are conditioned alike. A source that stops (the
//! armband lost, a recording over) sends nothing more: in realtime the EMG goes stale and the
//! arm holds until the run ends; the fault is in the role's results.

use crate::devices::{self, EmgDevice};
use crate::pipeline::context::{
    RoleContext, RoleResults, hop_histogram, record_hop, termination_requested, wait_attached, waitset,
};
use crate::pipeline::ipc::{LOOP_BUFFER, Outbox};
use crate::pipeline::pace::EMG_LEAD;
use crate::pipeline::persist::{Persist, Sent};
use acrl_emg::{Conditioner, EmgSimulator, samples_through_tick};
use acrl_shared::clock::{now_ns, sleep_until_ns};
use acrl_shared::devices::{EmgBackend, ReplayPace};
use acrl_shared::messages::{EmgSample, Header, JointState, RoleStatus};
use acrl_shared::seeds::{Stream, stream_seed};
use acrl_shared::services::{Role, Topic};
use acrl_shared::world::Intent;
use acrl_shared::{Config, Mode};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Duration;

/// How often an armband's samples are taken in (and thrown away) while the run has not ticked
/// yet, so that they do not pile up in the line.
const DRAIN_EVERY: Duration = Duration::from_millis(100);

/// The simulated person's EMG, sample by sample: all the role must not lose.
#[derive(Serialize, Deserialize)]
struct Source {
    sim: EmgSimulator,
    conditioner: Conditioner,
    /// Samples taken so far.
    taken: u64,
    /// In lockstep, the last tick whose samples have all been sent.
    emitted_through: Option<u64>,
    /// In lockstep, the samples of the last two ticks sent.
    sent: Sent<EmgSample>,
}

impl Source {
    /// Takes sample `self.taken` (time `taken / rate`) and returns it conditioned.
    fn take(&mut self, person: &mut Intent) -> ([f64; acrl_emg::CHANNELS], f64) {
        let raw = self.sim.next(person.reach(self.taken));
        let s_emg = self.conditioner.push(&raw);
        self.taken += 1;
        (raw, s_emg)
    }

    /// Conditions the next sample, `raw`, of a hardware or recorded source.
    fn condition(&mut self, raw: &[f64; acrl_emg::CHANNELS]) -> f64 {
        let s_emg = self.conditioner.push(raw);
        self.taken += 1;
        s_emg
    }
}

/// A raw sample of a device: its recorded time (seconds, for a replay) and its channels.
type DeviceSample = (Option<f64>, [f64; acrl_emg::CHANNELS]);

/// Why a device gives no more samples.
enum Stopped {
    /// The armband was lost.
    Fault(String),
    /// The recording is over.
    Ended,
}

/// A hardware or recorded EMG source. It is not saved: a restarted process reconnects to the
/// armband, or reopens the recording and goes on from the sample it had got to.
struct Device {
    source: EmgDevice,
    /// A sample taken but not yet handed out.
    ahead: Option<DeviceSample>,
    /// Why and at which tick it stopped giving samples.
    stopped: Option<(Stopped, u64)>,
}

impl Device {
    /// The source `devices.emg` names, `None` for the simulated person; a replay skips the
    /// `taken` samples an earlier process of this run has sent.
    fn open(cfg: &Config, taken: u64) -> Result<Option<Self>, String> {
        if let EmgBackend::Myo { path } = &cfg.devices.emg
            && cfg.run.mode == Mode::Lockstep
        {
            return Err(devices::myo_needs_realtime(path));
        }
        let Some(mut source) = devices::open_emg(cfg)? else { return Ok(None) };
        match &mut source {
            EmgDevice::Myo(m) => {
                eprintln!(
                    "acrl emg: Myo {} (firmware {}) streaming raw EMG",
                    m.address(),
                    m.firmware_version()
                );
            }
            EmgDevice::Replay(r) => {
                let rec = r.recording();
                eprintln!(
                    "acrl emg: replaying {} samples ({:.1} s) of {}, {} pace",
                    rec.samples.len(),
                    rec.duration_s(),
                    rec.source,
                    r.pace().name()
                );
                for _ in 0..taken {
                    if r.next().is_none() {
                        break;
                    }
                }
            }
        }
        Ok(Some(Self { source, ahead: None, stopped: None }))
    }

    /// True for a replay that each tick takes the samples the EMG rate gives it.
    fn paced_by_ticks(&self) -> bool {
        matches!(&self.source, EmgDevice::Replay(r) if r.pace() == ReplayPace::Lockstep)
    }

    /// The next raw sample; `None` once the source has stopped (at `tick`, said once).
    fn next_raw(&mut self, tick: u64) -> Option<DeviceSample> {
        if let Some(s) = self.ahead.take() {
            return Some(s);
        }
        if self.stopped.is_some() {
            return None;
        }
        match &mut self.source {
            EmgDevice::Myo(m) => match m.next_sample() {
                Ok(raw) => return Some((None, raw)),
                Err(e) => {
                    eprintln!("acrl emg: {e}: no EMG from tick {tick} on (the arm holds once it is stale)");
                    self.stopped = Some((Stopped::Fault(e.message), tick));
                }
            },
            EmgDevice::Replay(r) => match r.next() {
                Some((t, raw)) => return Some((Some(t), raw)),
                None => {
                    eprintln!("acrl emg: the replay of {} ended at tick {tick}", r.recording().source);
                    self.stopped = Some((Stopped::Ended, tick));
                }
            },
        }
        None
    }

    /// Why the source stopped, for a run that cannot go on without it.
    fn why_stopped(&self) -> String {
        match (&self.stopped, &self.source) {
            (Some((Stopped::Fault(m), _)), _) => m.clone(),
            (_, EmgDevice::Replay(r)) => format!(
                "the replay of {} ended before the run's last tick: set devices.replay.repeat = true, or run fewer steps",
                r.recording().source
            ),
            _ => "the EMG source stopped".into(),
        }
    }

    /// Gets ready for a run whose tick 0 sensed at `epoch`: an armband's samples from before
    /// are thrown away, a replay's samples of the time gone by are skipped (counted in `src`).
    fn start_at(&mut self, epoch: u64, src: &mut Source) {
        let elapsed_s = now_ns().saturating_sub(epoch) as f64 / 1e9;
        if matches!(self.source, EmgDevice::Myo(_)) {
            self.drain(0);
            return;
        }
        while let Some(s) = self.next_raw(0) {
            if s.0.is_none_or(|t| t >= elapsed_s) {
                self.ahead = Some(s);
                break;
            }
            src.taken += 1;
        }
    }

    /// Takes in an armband's samples and throws them away.
    fn drain(&mut self, tick: u64) {
        if let EmgDevice::Myo(m) = &mut self.source
            && self.stopped.is_none()
            && let Err(e) = m.discard_pending()
        {
            eprintln!("acrl emg: {e}: no EMG from tick {tick} on");
            self.stopped = Some((Stopped::Fault(e.message), tick));
        }
    }

    /// Lets the source go and adds what became of it to the role's results.
    fn close(self, extra: &mut BTreeMap<String, serde_json::Value>) {
        let ended_at = match &self.stopped {
            Some((Stopped::Ended, tick)) => Some(*tick),
            _ => None,
        };
        match self.source {
            EmgDevice::Myo(m) => {
                let info = serde_json::json!({
                    "address": m.address(),
                    "firmware": m.firmware_version(),
                    "notifications": m.notifications(),
                });
                extra.insert("myo".into(), info);
                m.close();
            }
            EmgDevice::Replay(r) => {
                let info = serde_json::json!({
                    "source": r.recording().source,
                    "recorded_samples": r.recording().samples.len(),
                    "laps": r.laps(),
                    "pace": r.pace().name(),
                    "ended_at_tick": ended_at,
                });
                extra.insert("replay".into(), info);
            }
        }
        if let Some((Stopped::Fault(fault), tick)) = self.stopped {
            extra.insert("device_fault".into(), fault.into());
            extra.insert("device_lost_at_tick".into(), tick.into());
        }
    }
}

fn publish(
    out: &Outbox<EmgSample>,
    n: u64,
    tick: u64,
    t_origin: u64,
    raw: [f64; 8],
    s_emg: f64,
    closes: bool,
) -> Result<(), String> {
    out.send(sample(n, tick, t_origin, raw, s_emg, closes))
}

/// Sample `n`, for tick `tick`; `closes` if it is that tick's last.
fn sample(n: u64, tick: u64, t_origin: u64, raw: [f64; 8], s_emg: f64, closes: bool) -> EmgSample {
    let header = Header::new(n, t_origin, now_ns());
    EmgSample { header, tick, raw, s_emg, closes_tick: u32::from(closes), reserved: 0 }
}

pub fn run(ctx: &mut RoleContext) -> Result<u64, String> {
    let cfg = ctx.cfg.clone();
    let out = ctx.outbox::<EmgSample>(Topic::Emg)?;
    let joints = ctx.ipc.inbox_woken_by::<JointState>(Topic::JointState, Topic::Ticks, LOOP_BUFFER)?;
    let refresh = ctx.refresh_listener()?;
    let ws = waitset()?;
    let g_joint = ws.attach_notification(joints.listener()).map_err(|e| format!("{e:?}"))?;
    let g_refresh = ws.attach_notification(&refresh).map_err(|e| format!("{e:?}"))?;
    let attached = [(&g_joint, joints.listener()), (&g_refresh, &refresh)];
    let mut person = Intent::of(&cfg);
    let fresh = Source {
        sim: EmgSimulator::new(&cfg.emg, stream_seed(cfg.run.seed, Stream::Emg)),
        conditioner: Conditioner::new(&cfg.emg),
        taken: 0,
        emitted_through: None,
        // The samples of every tick taken ahead of the arm, and one more.
        sent: Sent::new(
            (EMG_LEAD as usize + 2) * (cfg.emg.sample_rate_hz / cfg.run.rate_hz).ceil() as usize + 2,
        ),
    };
    let (mut persist, restored) = Persist::open(ctx, &fresh)?;
    let resumed = restored.is_some();
    let mut src = restored.map_or(fresh, |(_, s)| s);
    let mut hop = hop_histogram(Topic::JointState, Role::Emg);
    let (emg_rate, rate) = (cfg.emg.sample_rate_hz, cfg.run.rate_hz);
    let lockstep = cfg.run.mode == Mode::Lockstep;
    let steps = cfg.run.steps;
    let mut device = Device::open(&cfg, src.taken)?;
    ctx.announce(RoleStatus::READY, src.emitted_through.unwrap_or(0));
    if resumed {
        src.sent.resend(&out)?;
    }

    if lockstep || device.as_ref().is_some_and(Device::paced_by_ticks) {
        // The first ticks' samples before anything starts; then ahead of the arm.
        let mut emit_through =
            |tick: u64, src: &mut Source, device: &mut Option<Device>| -> Result<(), String> {
                let until = samples_through_tick(tick, emg_rate, rate);
                let t = now_ns();
                while src.taken < until {
                    let n = src.taken;
                    let (raw, s) = match device {
                        None => src.take(&mut person),
                        Some(d) => match d.next_raw(tick) {
                            Some((_, raw)) => (raw, src.condition(&raw)),
                            // A lockstep run cannot tick without its EMG.
                            None if lockstep => return Err(d.why_stopped()),
                            None => break,
                        },
                    };
                    src.sent.send_quietly(&out, sample(n, tick, t, raw, s, src.taken == until))?;
                }
                out.wake();
                src.emitted_through = src.emitted_through.max(Some(tick));
                Ok(())
            };
        // Ahead of the arm by `EMG_LEAD` ticks, never past the run's last tick (its
        // samples would come after the end, and a recording of the run would end in some).
        // A replay paced by the ticks of a realtime run stays one tick ahead: there the
        // features take the newest sample, which must not be from a later tick than theirs.
        let lead = if lockstep { EMG_LEAD } else { 1 };
        let ahead = |seen: Option<u64>| seen.map_or(lead - 1, |k| k + lead).min(steps.saturating_sub(1));
        let mut catch_up =
            |through: u64, src: &mut Source, device: &mut Option<Device>| -> Result<(), String> {
                let from = src.emitted_through.map_or(0, |e| e + 1);
                for tick in from..=through {
                    emit_through(tick, src, device)?;
                }
                Ok(())
            };
        if src.emitted_through.is_none() {
            catch_up(ahead(None), &mut src, &mut device)?;
            persist.save(0, &src)?;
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
                    return finish(ctx, src.taken, hop, device);
                }
                // A tick already seen (a restarted arm sends it again) emits nothing new.
                let through = ahead(Some(js.header.seq));
                if src.emitted_through.is_none_or(|e| through > e) {
                    catch_up(through, &mut src, &mut device)?;
                    persist.save(js.header.seq, &src)?;
                    ctx.progress(js.header.seq);
                }
            }
            if woken.stop {
                break;
            }
        }
    } else if let Some(dev) = device.as_mut() {
        // Free-running at the device's pace: an armband's, or the recorded times.
        let period_ns = 1e9 / rate;
        let epoch = loop {
            if let Some(js) = joints.receive()?
                && !js.header.is_warmup()
            {
                if js.header.is_end() {
                    return finish(ctx, src.taken, hop, device);
                }
                break js.header.t_origin_ns.saturating_sub((js.header.seq as f64 * period_ns) as u64);
            }
            if wait_attached(&ws, &attached, Some(DRAIN_EVERY))?.stop {
                return finish(ctx, src.taken, hop, device);
            }
            dev.drain(0);
        };
        // The tick whose sensing a sample taken at `t` comes before.
        let tick_of = |t: u64| (t.saturating_sub(epoch) as f64 / period_ns).ceil() as u64;
        dev.start_at(epoch, &mut src);
        'device: loop {
            match dev.next_raw(tick_of(now_ns())) {
                Some((recorded, raw)) => {
                    let t = match recorded {
                        Some(t_s) => {
                            let at = epoch + (t_s * 1e9) as u64;
                            sleep_until_ns(at);
                            at
                        }
                        None => now_ns(),
                    };
                    let (n, tick) = (src.taken, tick_of(t));
                    let s = src.condition(&raw);
                    // Whether a sample closes its tick is known only in lockstep.
                    publish(&out, n, tick, t, raw, s, false)?;
                    out.wake();
                    persist.save(tick, &src)?;
                    ctx.progress(tick);
                }
                None => {
                    // Nothing more to send: the EMG goes stale and the arm holds until the end.
                    let woken = wait_attached(&ws, &attached, None)?;
                    if woken.fired(1) {
                        out.refresh();
                    }
                    if woken.stop {
                        break;
                    }
                }
            }
            while let Some(js) = joints.receive()? {
                if js.header.is_end() {
                    break 'device;
                }
            }
            joints.drain_events();
            if refresh.try_wait(|_| {}).is_ok_and(|n| n > 0) {
                out.refresh();
            }
            if termination_requested(&ctx.ipc) {
                break;
            }
        }
    } else {
        // Free-running on the run's clock: tick k senses at epoch + k / rate.
        let period_ns = 1e9 / rate;
        let epoch = loop {
            if let Some(js) = joints.receive()?
                && !js.header.is_warmup()
            {
                break js.header.t_origin_ns.saturating_sub((js.header.seq as f64 * period_ns) as u64);
            }
            if wait_attached(&ws, &attached, None)?.stop {
                return finish(ctx, src.taken, hop, device);
            }
        };
        let sample_ns = 1e9 / emg_rate;
        // After an outage the samples of the time it was down do not exist.
        let now_sample = (now_ns().saturating_sub(epoch) as f64 / sample_ns) as u64;
        src.taken = src.taken.max(now_sample);
        'sampling: loop {
            let n = src.taken;
            let t = epoch + (n as f64 * sample_ns) as u64;
            sleep_until_ns(t);
            // The tick whose sensing this sample is the last one before.
            let tick = (n as f64 * rate / emg_rate).ceil() as u64;
            let closes = samples_through_tick(tick, emg_rate, rate) == n + 1;
            let (raw, s) = src.take(&mut person);
            publish(&out, n, tick, t, raw, s, closes)?;
            out.wake();
            persist.save(tick, &src)?;
            ctx.progress(tick);
            // Free-running, it only looks at the ticks for the end of the run (so it keeps
            // no hop latency in this mode: it does not wait for them).
            while let Some(js) = joints.receive()? {
                if js.header.is_end() {
                    break 'sampling;
                }
            }
            joints.drain_events();
            if refresh.try_wait(|_| {}).is_ok_and(|n| n > 0) {
                out.refresh();
            }
            if termination_requested(&ctx.ipc) {
                break;
            }
        }
    }
    finish(ctx, src.taken, hop, device)
}

fn finish(
    ctx: &RoleContext,
    samples: u64,
    hop: acrl_shared::latency::LatencyHistogram,
    device: Option<Device>,
) -> Result<u64, String> {
    let mut results = RoleResults { ticks: samples, histograms: vec![hop], ..Default::default() };
    results.extra.insert("samples".into(), samples.into());
    results.extra.insert("device".into(), ctx.cfg.devices.emg.to_string().into());
    if let Some(d) = device {
        d.close(&mut results.extra);
    }
    ctx.write_results(&results)?;
    Ok(samples)
}
