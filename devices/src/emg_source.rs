//! The EMG source of the emg role when it is not the simulated person: a Myo armband or a
//! replayed recording, with what became of it. It is not saved: a restarted process reconnects
//! to the armband, or reopens the recording and goes on from the sample it had got to.

use super::report::{DeviceFault, MyoReport, RemoteEmgReport, ReplayReport};
use super::{DeviceError, EmgDevice, FaultKind, myo_needs_realtime, open_emg};
use acrl_emg::RawEmg;
use acrl_shared::clock::now_ns;
use acrl_shared::devices::{EmgBackend, ReplayPace};
use acrl_shared::{Config, Mode};

/// A raw sample of a device: its recorded time (seconds, for a replay) and its channels.
pub type DeviceSample = (Option<f64>, RawEmg);

/// Why a device gives no more samples.
enum Stopped {
    /// The armband was lost.
    Fault(String),
    /// The recording is over.
    Ended,
}

/// How long a remote source's next sample is waited for before the role looks again later.
const REMOTE_WAIT: std::time::Duration = std::time::Duration::from_millis(50);

/// What a source reports at the end.
#[derive(Debug, Clone, Default)]
pub struct EmgSourceReport {
    pub myo: Option<MyoReport>,
    pub replay: Option<ReplayReport>,
    pub remote: Option<RemoteEmgReport>,
    pub fault: DeviceFault,
}

/// A hardware or recorded EMG source.
pub struct EmgSource {
    source: EmgDevice,
    /// A sample taken but not yet handed out.
    ahead: Option<DeviceSample>,
    /// Why and at which tick it stopped giving samples.
    stopped: Option<(Stopped, u64)>,
}

impl EmgSource {
    /// The source `devices.emg` names, `None` for the simulated person; a replay skips the
    /// `taken` samples an earlier process of this run has sent.
    pub fn open(cfg: &Config, taken: u64) -> Result<Option<Self>, DeviceError> {
        if let EmgBackend::Myo { path } = &cfg.devices.emg
            && cfg.run.mode == Mode::Lockstep
        {
            return Err(DeviceError::new(FaultKind::Unavailable, myo_needs_realtime(path)));
        }
        let Some(mut source) = open_emg(cfg)? else { return Ok(None) };
        match &mut source {
            EmgDevice::Myo(m) => {
                tracing::info!("Myo {} (firmware {}) streaming raw EMG", m.address(), m.firmware_version());
            }
            EmgDevice::Replay(r) => {
                let rec = r.recording();
                tracing::info!(
                    "replaying {} samples ({:.1} s) of {}, {} pace",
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
            EmgDevice::Remote(_) => tracing::info!("raw EMG from {} on Zenoh", cfg.devices.emg),
        }
        Ok(Some(Self { source, ahead: None, stopped: None }))
    }

    /// True for a replay that each tick takes the samples the EMG rate gives it.
    pub fn paced_by_ticks(&self) -> bool {
        matches!(&self.source, EmgDevice::Replay(r) if r.pace() == ReplayPace::Lockstep)
    }

    /// The next raw sample; `None` once the source has stopped (at `tick`, said once).
    pub fn next_raw(&mut self, tick: u64) -> Option<DeviceSample> {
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
                    tracing::error!("{e}: no EMG from tick {tick} on (the arm holds once it is stale)");
                    self.stopped = Some((Stopped::Fault(e.message), tick));
                }
            },
            EmgDevice::Replay(r) => match r.next() {
                Some((t, raw)) => return Some((Some(t), raw)),
                None => {
                    tracing::info!("the replay of {} ended at tick {tick}", r.recording().source);
                    self.stopped = Some((Stopped::Ended, tick));
                }
            },
            // A quiet link is no end: the samples come again when it does.
            EmgDevice::Remote(r) => return r.next(REMOTE_WAIT).map(|raw| (None, raw)),
        }
        None
    }

    /// Why the source stopped, for a run that cannot go on without it.
    pub fn why_stopped(&self) -> String {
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
    /// are thrown away; a replay's samples of the time gone by are skipped, and their number
    /// returned.
    pub fn start_at(&mut self, epoch: u64) -> u64 {
        let elapsed_s = now_ns().saturating_sub(epoch) as f64 / 1e9;
        if matches!(self.source, EmgDevice::Myo(_) | EmgDevice::Remote(_)) {
            self.drain(0);
            return 0;
        }
        let mut skipped = 0;
        while let Some(s) = self.next_raw(0) {
            if s.0.is_none_or(|t| t >= elapsed_s) {
                self.ahead = Some(s);
                break;
            }
            skipped += 1;
        }
        skipped
    }

    /// Takes in an armband's (or a remote source's) samples and throws them away.
    pub fn drain(&mut self, tick: u64) {
        if let EmgDevice::Remote(r) = &self.source {
            r.discard_pending();
        }
        if let EmgDevice::Myo(m) = &mut self.source
            && self.stopped.is_none()
            && let Err(e) = m.discard_pending()
        {
            tracing::error!("{e}: no EMG from tick {tick} on");
            self.stopped = Some((Stopped::Fault(e.message), tick));
        }
    }

    /// Lets the source go and says what became of it.
    pub fn close(self) -> EmgSourceReport {
        let ended_at_tick = match &self.stopped {
            Some((Stopped::Ended, tick)) => Some(*tick),
            _ => None,
        };
        let mut report = EmgSourceReport::default();
        match self.source {
            EmgDevice::Myo(m) => {
                report.myo = Some(MyoReport {
                    address: m.address(),
                    firmware: m.firmware_version(),
                    notifications: m.notifications(),
                });
                m.close();
            }
            EmgDevice::Replay(r) => {
                report.replay = Some(ReplayReport {
                    source: r.recording().source.clone(),
                    recorded_samples: r.recording().samples.len() as u64,
                    laps: r.laps(),
                    pace: r.pace().name().to_string(),
                    ended_at_tick,
                });
            }
            EmgDevice::Remote(r) => report.remote = Some(r.close()),
        }
        if let Some((Stopped::Fault(fault), tick)) = self.stopped {
            report.fault = DeviceFault { device_fault: Some(fault), device_lost_at_tick: Some(tick) };
        }
        report
    }
}
