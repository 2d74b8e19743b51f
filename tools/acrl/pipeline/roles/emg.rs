//! The `emg` role: EMG acquisition and conditioning. It publishes every raw sample with each
//! joint's conditioned `s_emg` after it. In lockstep it is driven by the ticks (the samples of tick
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

use crate::devices::emg_source::EmgSource;
use crate::pipeline::pace::EMG_LEAD;
use crate::pipeline::results::EmgResults;
use crate::pipeline::runtime::{Emit, FreeRole, RoleError, Session, Tick, TickRole, Wiring};
use acrl_arm::JointVec;
use acrl_emg::{EmgAcquisition, RawEmg, samples_through_tick};
use acrl_shared::clock::{now_ns, sleep_until_ns};
use acrl_shared::devices::{EmgBackend, ReplayPace};
use acrl_shared::messages::{EmgSample, Header, JointState};
use acrl_shared::services::Topic;
use acrl_shared::world::emg_acquisition;
use acrl_shared::{Config, Mode};
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// How often an armband's samples are taken in (and thrown away) while the run has not ticked
/// yet, so that they do not pile up in the line.
const DRAIN_EVERY: Duration = Duration::from_millis(100);

/// The EMG taken so far: all the role must not lose.
#[derive(Serialize, Deserialize)]
pub struct EmgState {
    acq: EmgAcquisition,
    /// In lockstep, the last tick whose samples have all been sent.
    emitted_through: Option<u64>,
}

/// The emg role: the simulated person's EMG, or a device's, conditioned.
pub struct EmgRole {
    cfg: Config,
    lockstep: bool,
    /// The ticks it runs ahead of the arm when the ticks drive it.
    lead: u64,
    device: Option<EmgSource>,
    /// On its own clock: when tick 0 sensed.
    epoch_ns: u64,
}

impl EmgRole {
    pub fn new(session: &Session) -> Self {
        let cfg = session.cfg.clone();
        let lockstep = cfg.run.mode == Mode::Lockstep;
        // A replay paced by the ticks of a realtime run stays one tick ahead: there the features
        // take the newest sample, which must not be from a later tick than theirs.
        let lead = if lockstep { EMG_LEAD } else { 1 };
        Self { cfg, lockstep, lead, device: None, epoch_ns: 0 }
    }

    /// Whether the ticks drive it (lockstep, or a replay each tick takes its samples from), or
    /// it runs on its own clock.
    pub fn driven_by_ticks(cfg: &Config) -> bool {
        let paced_replay = matches!(cfg.devices.emg, EmgBackend::Replay { .. })
            && cfg.devices.replay.pace == ReplayPace::Lockstep;
        cfg.run.mode == Mode::Lockstep || paced_replay
    }

    /// The tick through which the samples are sent once tick `seen` has been sensed: `lead`
    /// ahead, never past the run's last tick (its samples would come after the end).
    fn ahead(&self, seen: Option<u64>) -> u64 {
        seen.map_or(self.lead - 1, |k| k + self.lead).min(self.cfg.run.steps.saturating_sub(1))
    }

    /// Sends the samples of every tick not sent yet through `through`.
    fn catch_up(
        &mut self,
        st: &mut EmgState,
        out: &mut Emit<'_, EmgSample>,
        through: u64,
    ) -> Result<(), RoleError> {
        let from = st.emitted_through.map_or(0, |e| e + 1);
        for tick in from..=through {
            self.emit_through(st, out, tick)?;
        }
        Ok(())
    }

    /// Sends the samples of tick `tick`: those taken by the time it senses.
    fn emit_through(
        &mut self,
        st: &mut EmgState,
        out: &mut Emit<'_, EmgSample>,
        tick: u64,
    ) -> Result<(), RoleError> {
        let until = samples_through_tick(tick, self.cfg.emg.sample_rate_hz, self.cfg.run.rate_hz);
        let t = now_ns();
        while st.acq.taken() < until {
            let n = st.acq.taken();
            let (raw, s) = match &mut self.device {
                None => st.acq.next_sample(),
                Some(d) => match d.next_raw(tick) {
                    Some((_, raw)) => (raw, st.acq.condition(&raw)),
                    // A lockstep run cannot tick without its EMG.
                    None if self.lockstep => return Err(RoleError::Device(d.why_stopped())),
                    None => break,
                },
            };
            out.send(sample(n, tick, t, raw, s, st.acq.joints(), st.acq.taken() == until))?;
        }
        st.emitted_through = st.emitted_through.max(Some(tick));
        Ok(())
    }

    fn results(&mut self, st: &EmgState) -> EmgResults {
        let report = self.device.take().map(EmgSource::close).unwrap_or_default();
        EmgResults {
            samples: st.acq.taken(),
            device: self.cfg.devices.emg.to_string(),
            myo: report.myo,
            replay: report.replay,
            remote: report.remote,
            fault: report.fault,
        }
    }
}

/// Sample `n`, for tick `tick`, with each of `joints` joints' `s_emg`; `closes` if it is that
/// tick's last.
fn sample(
    n: u64,
    tick: u64,
    t_origin: u64,
    raw: RawEmg,
    s_emg: JointVec,
    joints: usize,
    closes: bool,
) -> EmgSample {
    let header = Header::new(n, t_origin, now_ns());
    EmgSample {
        header,
        tick,
        raw,
        s_emg: s_emg.into(),
        closes_tick: u32::from(closes),
        joints: joints as u32,
    }
}

impl TickRole for EmgRole {
    type Ticks = JointState;
    type Reads = JointState;
    type Out = EmgSample;
    type State = EmgState;
    type Results = EmgResults;
    const OUT: Topic = Topic::Emg;

    fn wiring(&self) -> Wiring {
        let per_tick = (self.cfg.emg.sample_rate_hz / self.cfg.run.rate_hz).ceil() as usize;
        // The samples of every tick taken ahead of the arm, and one more.
        Wiring::ahead((EMG_LEAD as usize + 2) * per_tick + 2)
    }

    fn fresh(&self) -> EmgState {
        EmgState { acq: emg_acquisition(&self.cfg, self.cfg.run.seed), emitted_through: None }
    }

    fn open(&mut self, st: &EmgState) -> Result<(), RoleError> {
        self.device =
            EmgSource::open(&self.cfg, st.acq.taken()).map_err(|e| RoleError::Device(e.to_string()))?;
        Ok(())
    }

    /// The first ticks' samples before anything starts.
    fn prime(&mut self, st: &mut EmgState, out: &mut Emit<'_, EmgSample>) -> Result<(), RoleError> {
        self.catch_up(st, out, self.ahead(None))
    }

    fn step(
        &mut self,
        st: &mut EmgState,
        tick: &Tick<JointState>,
        out: &mut Emit<'_, EmgSample>,
    ) -> Result<(), RoleError> {
        let through = self.ahead(Some(tick.k));
        if st.emitted_through.is_none_or(|e| through > e) {
            self.catch_up(st, out, through)?;
        }
        Ok(())
    }

    fn finish(&mut self, st: &EmgState) -> EmgResults {
        self.results(st)
    }
}

impl FreeRole for EmgRole {
    type Out = EmgSample;
    type State = EmgState;
    type Results = EmgResults;
    const OUT: Topic = Topic::Emg;

    fn fresh(&self) -> EmgState {
        TickRole::fresh(self)
    }

    fn open(&mut self, st: &EmgState) -> Result<(), RoleError> {
        TickRole::open(self, st)
    }

    fn idle_every(&self) -> Option<Duration> {
        self.device.is_some().then_some(DRAIN_EVERY)
    }

    fn idle(&mut self) {
        if let Some(d) = &mut self.device {
            d.drain(0);
        }
    }

    fn start(&mut self, st: &mut EmgState, epoch_ns: u64) {
        self.epoch_ns = epoch_ns;
        let gone_by = match &mut self.device {
            Some(d) => d.start_at(epoch_ns),
            // After an outage the samples of the time it was down do not exist.
            None => {
                let now =
                    (now_ns().saturating_sub(epoch_ns) as f64 / (1e9 / self.cfg.emg.sample_rate_hz)) as u64;
                now.saturating_sub(st.acq.taken())
            }
        };
        st.acq.skip(gone_by);
    }

    fn next(&mut self, st: &mut EmgState, out: &mut Emit<'_, EmgSample>) -> Result<Option<u64>, RoleError> {
        let (emg_rate, rate) = (self.cfg.emg.sample_rate_hz, self.cfg.run.rate_hz);
        let period_ns = 1e9 / rate;
        // The tick whose sensing a sample taken at `t` comes before.
        let tick_of = |t: u64| (t.saturating_sub(self.epoch_ns) as f64 / period_ns).ceil() as u64;
        let n = st.acq.taken();
        let Some(device) = &mut self.device else {
            // The simulated person, on the run's clock: sample n is taken at epoch + n / rate.
            let t = self.epoch_ns + (n as f64 * (1e9 / emg_rate)) as u64;
            sleep_until_ns(t);
            let tick = (n as f64 * rate / emg_rate).ceil() as u64;
            let closes = samples_through_tick(tick, emg_rate, rate) == n + 1;
            let (raw, s) = st.acq.next_sample();
            out.send(sample(n, tick, t, raw, s, st.acq.joints(), closes))?;
            return Ok(Some(tick));
        };
        // A device, at its own pace: an armband's, or the recorded times.
        let Some((recorded, raw)) = device.next_raw(tick_of(now_ns())) else { return Ok(None) };
        let t = match recorded {
            Some(t_s) => {
                let at = self.epoch_ns + (t_s * 1e9) as u64;
                sleep_until_ns(at);
                at
            }
            None => now_ns(),
        };
        let tick = tick_of(t);
        let s = st.acq.condition(&raw);
        // Whether a sample closes its tick is known only when the ticks drive it.
        out.send(sample(n, tick, t, raw, s, st.acq.joints(), false))?;
        Ok(Some(tick))
    }

    fn finish(&mut self, st: &EmgState) -> EmgResults {
        self.results(st)
    }
}
