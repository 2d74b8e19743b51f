//! The hardware backends of the `arm` and `emg` roles and the simulated devices they are tested
//! against:
//!
//! - [`dynamixel`]: a chain of Dynamixel X-series servos on one bus, one per joint (Protocol
//!   2.0, through the `dynamixel2` crate), with [`sim_servo`] the simulated chain on a pty;
//! - [`nao`]: joints of an Aldebaran Nao's left arm through NAOqi, by a bridge on its Python
//!   binding, with `acrl sim-device nao` a simulated Nao on the same binding;
//! - [`myo`]: a Myo armband's raw EMG through the BLED112 dongle (BGAPI), with [`sim_dongle`]
//!   the simulated dongle and armband on a pty (the emg role conditions each joint's channel
//!   group of the raw channels, whatever their source);
//! - [`replay`]: raw EMG from an earlier run's `recording.mcap` or from a CSV.
//!
//! The protocols are pure ([`dynamixel_protocol`], [`bgapi`]); the I/O is in thin wrappers.
//! Which backend a run uses is configuration (`devices.arm`, `devices.emg`), never code.

pub mod actuator;
pub mod bgapi;
pub mod dynamixel;
pub mod dynamixel_protocol;
pub mod emg_source;
pub mod myo;
pub mod nao;
pub mod preflight;
#[cfg(any(test, feature = "sim"))]
pub mod pty;
pub mod replay;
pub mod ros2;
pub use acrl_node::device_report as report;
pub use preflight::{PreflightError, preflight};
#[cfg(feature = "sim")]
pub mod sim;
#[cfg(any(test, feature = "sim"))]
pub mod sim_dongle;
#[cfg(any(test, feature = "sim"))]
pub mod sim_servo;
#[cfg(feature = "sim")]
pub use sim::{SimDeviceError, SimDeviceOptions, run_sim_device, run_sim_device_with, run_sim_nao};

use acrl_shared::Config;
use acrl_shared::devices::{ArmBackend, EmgBackend};
use std::fmt;
use std::path::Path;
use std::time::Duration;

/// What kind of trouble a device is in; the roles hold the arm on any of them and stop
/// talking to a device that is [`DeviceError::is_lost`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// The device could not be opened or set up (missing, busy, permissions, wrong model).
    Unavailable,
    /// It did not answer in time.
    NoAnswer,
    /// It answered with an error status.
    ErrorStatus,
    /// It answered something that does not parse.
    Protocol,
    /// It is gone (unplugged, powered off, out of range).
    Gone,
}

/// A device failure with a message that names the device and says what happened.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceError {
    /// What kind of failure.
    pub kind: FaultKind,
    /// What happened, naming the device.
    pub message: String,
    /// True once the backend has given the device up: it does no more I/O.
    pub lost: bool,
}

impl DeviceError {
    /// A failure the backend may recover from.
    pub fn new(kind: FaultKind, message: impl Into<String>) -> Self {
        Self { kind, message: message.into(), lost: matches!(kind, FaultKind::Gone) }
    }

    /// A failure after which the device is given up.
    pub fn lost(kind: FaultKind, message: impl Into<String>) -> Self {
        Self { kind, message: message.into(), lost: true }
    }

    /// True if the backend has given the device up.
    pub fn is_lost(&self) -> bool {
        self.lost
    }
}

impl fmt::Display for DeviceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for DeviceError {}

impl From<DeviceError> for String {
    fn from(e: DeviceError) -> Self {
        e.message
    }
}

/// The longest any backend waits for anything: a day stands for "for ever" without making a
/// deadline overflow.
const LONGEST_WAIT: Duration = Duration::from_secs(86_400);

/// `s` seconds as a wait, clamped to `0..=LONGEST_WAIT` (NaN is 0): a bad setting can make a
/// wait useless but never panic.
pub(crate) fn seconds(s: f64) -> Duration {
    if s.is_nan() || s <= 0.0 {
        return Duration::ZERO;
    }
    Duration::try_from_secs_f64(s).map_or(LONGEST_WAIT, |d| d.min(LONGEST_WAIT))
}

/// Why a serial device (the `thing` plugged in, e.g. "adapter") could not be opened, with a hint.
pub(crate) fn why_not_open(e: &std::io::Error, thing: &str) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => format!("no such device (is the {thing} plugged in?)"),
        std::io::ErrorKind::PermissionDenied => {
            "permission denied (is the user in the `dialout` group?)".into()
        }
        _ => e.to_string(),
    }
}

/// True if an I/O error says the device itself went away (rather than a timeout).
pub(crate) fn io_says_gone(e: &std::io::Error) -> bool {
    use std::io::ErrorKind;
    if matches!(e.kind(), ErrorKind::BrokenPipe | ErrorKind::NotFound | ErrorKind::UnexpectedEof) {
        return true;
    }
    // EIO: a hung-up tty; ENXIO / ENODEV: the device node has no device behind it any more.
    let errno = e.raw_os_error().map(rustix::io::Errno::from_raw_os_error);
    matches!(errno, Some(rustix::io::Errno::IO | rustix::io::Errno::NXIO | rustix::io::Errno::NODEV))
}

/// How close to its `theta_0` each servo must come when it homes, rad (about 6 ticks: a loaded
/// servo settles a few ticks off its goal).
pub const HOME_TOLERANCE: f64 = 0.01;

/// The servos of the joints on the bus `devices.arm` names, opened, torqued and (with
/// `devices.dynamixel.home`) moved to their `theta_0`; `None` when the arm is not a servo chain.
pub fn open_arm(cfg: &Config) -> Result<Option<dynamixel::DynamixelChain>, DeviceError> {
    let ArmBackend::Dynamixel { path } = &cfg.devices.arm else { return Ok(None) };
    let p = &cfg.devices.dynamixel;
    let joints = cfg.joints();
    let mut chain = dynamixel::DynamixelChain::open(path, p, &joints)?;
    if p.home {
        let mut theta_0 = acrl_arm::JointVec::zeros();
        for (t, j) in theta_0.iter_mut().zip(&joints) {
            *t = j.arm.theta_0;
        }
        chain.home(&theta_0, HOME_TOLERANCE, seconds(p.home_timeout_s))?;
    }
    Ok(Some(chain))
}

/// A hardware or recorded EMG source.
#[derive(Debug)]
pub enum EmgDevice {
    /// A Myo armband, streaming at its own 200 Hz.
    Myo(myo::MyoEmg),
    /// A recording.
    Replay(replay::Replay),
    /// An acquisition process on another host, on Zenoh.
    Remote(Box<acrl_bridge::emg::RemoteEmg>),
}

/// The EMG source `devices.emg` names, connected or loaded; `None` when the EMG is simulated.
pub fn open_emg(cfg: &Config) -> Result<Option<EmgDevice>, DeviceError> {
    match &cfg.devices.emg {
        EmgBackend::Sim => Ok(None),
        EmgBackend::Myo { path } => Ok(Some(EmgDevice::Myo(myo::MyoEmg::connect(path, &cfg.devices.myo)?))),
        EmgBackend::Replay { file } => replay::Replay::open(file, &cfg.devices.replay)
            .map(|r| Some(EmgDevice::Replay(r)))
            .map_err(|e| DeviceError::lost(FaultKind::Unavailable, e.to_string())),
        EmgBackend::Zenoh { topic } => {
            // Zenoh's threads take the scheduling of the thread that opens the session.
            let (topic, p) = (topic.clone(), cfg.devices.ros2.clone());
            let opened = std::thread::spawn(move || {
                acrl_node::rt::leave();
                acrl_bridge::emg::RemoteEmg::open(&topic, &p)
            })
            .join()
            .map_err(|_| DeviceError::lost(FaultKind::Unavailable, "the Zenoh thread panicked"))?;
            let remote = opened.map_err(|e| DeviceError::lost(FaultKind::Unavailable, e.to_string()))?;
            Ok(Some(EmgDevice::Remote(Box::new(remote))))
        }
    }
}

/// Why an armband on the dongle at `path` cannot drive a lockstep run.
pub fn myo_needs_realtime(path: &Path) -> String {
    format!(
        "devices.emg = myo:{}: an armband streams in real time, so it needs run.mode = \"realtime\" (--mode realtime)",
        path.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_config_opens_no_device_and_a_bad_replay_is_refused_early() {
        let cfg = Config::paper();
        assert!(open_arm(&cfg).unwrap().is_none());
        assert!(open_emg(&cfg).unwrap().is_none());
        preflight(&cfg).unwrap();
        let cfg = Config::load(None, &["devices.emg=replay:/nonexistent/emg.csv".into()]).unwrap();
        let e = preflight(&cfg).unwrap_err().to_string();
        assert!(e.starts_with("devices.emg: /nonexistent/emg.csv: cannot read"), "{e}");
        assert_eq!(open_emg(&cfg).unwrap_err().kind, FaultKind::Unavailable);
    }
}
